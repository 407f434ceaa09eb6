"""The exceptions drystack raises. Every one is a :class:`Error`; bad input
is also a :class:`ValueError`, so code that catches ``ValueError`` keeps
working."""


class Error(Exception):
    """Base class of every error drystack raises, with the library's message."""


class InvalidArgumentError(Error, ValueError):
    """An argument the library refuses: a wrong value, shape, dtype or name."""


class OutOfRangeError(InvalidArgumentError):
    """An action or index outside its range."""


class StateError(Error, RuntimeError):
    """A call the environment's state does not allow (stepping after the episode ended)."""


class PhysicsError(Error, RuntimeError):
    """The physics failed (a blow-up, or a rock it cannot simulate)."""
