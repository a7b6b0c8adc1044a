"""What the analysis programs share, apart from the programs themselves.

Task-neutral: ``runner`` (a study's options, its output policy and ``run_figure``, for any
registered task) and ``measures`` (units, medians, intervals, the first true success). The
throw's: ``throw_studies`` (the scenario its studies study, their checks, ``SharedThrows``),
``convergence`` (J by finite differences of S, the eigenvalue of I − Ĵ⁻¹J), ``two_models``
(the study ``analysis.local_model`` and ``analysis.modular`` share) and ``paper_table_render``
(the memo's table rendered). A program (a module of ``analysis/`` with a ``main()``) imports
these, never another program.
"""
