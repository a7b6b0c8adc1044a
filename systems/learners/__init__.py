"""The learning layer, free of Drake (numpy only) and of any one task.

``protocols``: the task interface (``Task``, ``TaskModel``, ``Learner`` and its optional parts,
``Outcome``); ``vectors``: the arrays every learner takes; ``model_adapters``: models Ŝ of one's
own (``LinearModel``, ``ScalarModel``); ``memo``: the memo's fixed- and refined-model learners
(Eq. 8-9, 19-21) and their eigenvalues (Eq. 15); ``sessions``: ``run_session``, its records and
stop rules; ``filtering``, ``local_model`` and ``context_surface``: learners for noise, for all
attempts, and for a changing context; ``modular``: the throw's modular learner (its modules are
the arm and the flight).
"""
