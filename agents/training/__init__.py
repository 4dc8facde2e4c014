"""Training a PPO explorer with stable-baselines3 (``occgrid-train``, :mod:`agents.training.train`).

The modules, one concern each: ``config`` (the options and their strict loading), ``envs``
(the training envs and VecNormalize), ``vector`` (SB3 VecEnvs over vector envs, in this
process or in workers), ``rollouts`` (the stepping they share), ``worker`` (the worker
processes), ``callbacks`` (episode log, evaluation, curriculum), ``checkpoints`` (save and
resume), ``plots`` (the training curve), ``train`` (:func:`~agents.training.train.train` and
the command line, re-exporting the names of the others) and ``zoo`` (rl-zoo3's training on
the vector env).

Importing this package imports no torch; most of its modules do (``rollouts`` and ``worker``
do not: the worker processes import only them).
"""
