"""The learning layer, free of Drake (numpy only) and of any one task.

``learning``: the task interface (``Task``, ``TaskModel``, ``Learner``), sessions and stop rules,
and the memo's fixed- and refined-model learners; ``filtering``, ``local_model`` and
``context_surface``: learners for noise, for all attempts, and for a changing context;
``modular``: the throw's modular learner (its modules are the arm and the flight).
"""
