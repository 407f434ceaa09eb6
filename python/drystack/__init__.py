"""drystack: dry-stone walls from irregular rocks.

:class:`StackEnv` is the thesis's stacking environment (PyBullet-exact by
default) as a Gymnasium environment, registered as ``drystack/Stack-v0``.
:class:`Planner` is the physics-checked planner on it, :func:`policy` the
named policies, :func:`evaluate` the thesis's Table 1, and
:mod:`drystack.ray` (with the ``ray`` extra) the same work as Ray tasks.
"""

from . import errors
from ._drystack import (
    Env,
    LabelFolder,
    Policy,
    Rock,
    Scene,
    VecEnv,
    elevation_map,
    site_for_stones,
    turned_object_map,
    version,
)
from ._drystack import rock_object_map as object_map
from .env import StackEnv
from .errors import Error, InvalidArgumentError, OutOfRangeError, PhysicsError, StateError
from .evaluation import Evaluation, evaluate
from .planner import Planner
from .vector import VecStackEnv

__version__ = version()


def policy(name: str, seed: int = 0) -> Policy:
    """A policy by name, as ``drystack evaluate --policy`` names it: "learned"
    (the shipped network, 8 yaws), "cross-correlation", "random-goal",
    "random", ... ``policy.act(observation)`` gives ``(action, yaw)``."""
    return Policy(name, seed)


__all__ = [
    "Env",
    "Error",
    "Evaluation",
    "InvalidArgumentError",
    "LabelFolder",
    "OutOfRangeError",
    "PhysicsError",
    "Planner",
    "Policy",
    "Rock",
    "Scene",
    "StackEnv",
    "StateError",
    "VecEnv",
    "VecStackEnv",
    "elevation_map",
    "errors",
    "evaluate",
    "object_map",
    "policy",
    "site_for_stones",
    "turned_object_map",
    "version",
]


def _register() -> None:
    import gymnasium

    if "drystack/Stack-v0" not in gymnasium.registry:
        gymnasium.register(id="drystack/Stack-v0", entry_point="drystack.env:StackEnv")


_register()
