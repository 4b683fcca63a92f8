"""The two systems of thesis 5.2.1, built from their shipped files in ``contactmip/data/models``."""
from .cartpole import CartPoleConfig, cartpole
from .humanoid import HumanoidConfig, humanoid

__all__ = ["CartPoleConfig", "cartpole", "HumanoidConfig", "humanoid"]
