"""Training a PPO explorer with stable-baselines3 (``occgrid-train``, :mod:`agents.training.train`).

The modules, one concern each: ``config`` (the options and their strict loading), ``envs``
(the training envs and VecNormalize), ``vector`` (all robots in one vector env),
``callbacks`` (episode log, evaluation, curriculum), ``checkpoints`` (save and resume),
``plots`` (the training curve) and ``train`` (:func:`~agents.training.train.train` and the
command line, re-exporting the names of the others).

Importing this package imports no torch; its modules do.
"""
