"""The exceptions drystack raises. Every one is a :class:`Error`; bad input
is also a :class:`ValueError`, so code that catches ``ValueError`` keeps
working.

:class:`Error` is made in the Rust core (``drystack._drystack.Error``); its
subclasses are made here, since each is also a builtin exception, and the
core raises them as typed classes (``pyo3::import_exception!``)."""

from ._drystack import Error

__all__ = ["Error", "InvalidArgumentError", "OutOfRangeError", "PhysicsError", "StateError"]


class InvalidArgumentError(Error, ValueError):
    """An argument the library refuses: a wrong value, shape, dtype or name."""


class OutOfRangeError(InvalidArgumentError):
    """An action or index outside its range."""


class StateError(Error, RuntimeError):
    """A call the environment's state does not allow (stepping after the episode ended)."""


class PhysicsError(Error, RuntimeError):
    """The physics failed (a blow-up, or a rock it cannot simulate)."""
