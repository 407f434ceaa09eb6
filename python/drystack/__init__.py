"""drystack: dry-stone walls from irregular rocks.

:class:`StackEnv` is the thesis's stacking environment (PyBullet-exact by
default) as a Gymnasium environment, registered as ``drystack/Stack-v0``.
"""

from . import errors
from ._drystack import Env, Policy, Rock, Scene, VecEnv, version
from .env import StackEnv
from .vector import VecStackEnv
from .errors import Error, InvalidArgumentError, OutOfRangeError, PhysicsError, StateError

__version__ = version()


def policy(name: str, seed: int = 0) -> Policy:
    """A policy by name, as ``drystack evaluate --policy`` names it: "learned"
    (the shipped network, 8 yaws), "cross-correlation", "random-goal",
    "random", ... ``policy.act(observation)`` gives ``(action, yaw)``."""
    return Policy(name, seed)

__all__ = [
    "Env",
    "Error",
    "InvalidArgumentError",
    "OutOfRangeError",
    "PhysicsError",
    "Policy",
    "Rock",
    "Scene",
    "StackEnv",
    "StateError",
    "VecEnv",
    "VecStackEnv",
    "errors",
    "policy",
    "version",
]


def _register() -> None:
    import gymnasium

    if "drystack/Stack-v0" not in gymnasium.registry:
        gymnasium.register(id="drystack/Stack-v0", entry_point="drystack.env:StackEnv")


_register()
