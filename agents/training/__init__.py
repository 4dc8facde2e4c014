"""Training a PPO explorer with stable-baselines3 (``occgrid-train``, :mod:`agents.training.train`).

Importing this package imports no torch; :mod:`agents.training.train` does.
"""
