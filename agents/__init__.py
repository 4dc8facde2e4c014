"""agents: explorers that act only on what the env exposes (sonar, odometry, belief grid).

``make_explorer(name, env, **kwargs)`` builds any of them by name; classic explorers import
no torch, the PPO explorer imports stable-baselines3 only when built.
"""

from agents.base import EXPLORERS, Explorer, make_explorer, register_explorer

__all__ = ["EXPLORERS", "Explorer", "make_explorer", "register_explorer"]
