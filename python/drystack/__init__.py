"""drystack: dry-stone walls from irregular rocks.

:class:`StackEnv` is the thesis's stacking environment (PyBullet-exact by
default) as a Gymnasium environment, registered as ``drystack/Stack-v0``.
"""

from . import errors
from ._drystack import Env, version
from .env import StackEnv
from .errors import Error, InvalidArgumentError, OutOfRangeError, PhysicsError, StateError

__version__ = version()

__all__ = [
    "Env",
    "Error",
    "InvalidArgumentError",
    "OutOfRangeError",
    "PhysicsError",
    "StackEnv",
    "StateError",
    "errors",
    "version",
]


def _register() -> None:
    import gymnasium

    if "drystack/Stack-v0" not in gymnasium.registry:
        gymnasium.register(id="drystack/Stack-v0", entry_point="drystack.env:StackEnv")


_register()
