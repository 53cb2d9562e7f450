"""The errors fx raises: one base class, one subclass per kind of fault.

Every message names the offending value and what would have been allowed, so the CLI can
print it as one line and exit with code 2.
"""


class FxError(Exception):
    """Base of every error fx raises on purpose."""


class ParameterError(FxError, ValueError):
    """An argument or parameter is of the wrong type, shape or range. key: the dotted name of the
    parameter it is about, when it is about one (the studio shows the message beside its control)."""

    def __init__(self, message: str, key: str | None = None):
        super().__init__(message)
        self.key = key


class RuntimeConfigError(FxError, RuntimeError):
    """fx.init() was asked for settings that conflict with the running Taichi runtime."""


class StabilityError(FxError):
    """A fixed step is larger than the integrator's stability bound for the scene's forces."""


class NumericalError(FxError, ArithmeticError):
    """The state became non-finite (NaN or Inf). particle: the smallest id that did; count: how many
    did, in the pool called pool, at the step numbered frame (None where the caller does not know)."""

    def __init__(self, message: str, particle: int | None = None, count: int | None = None, pool=None, frame=None):
        super().__init__(message)
        self.particle, self.count, self.pool, self.frame = particle, count, pool, frame


class CapacityError(FxError):
    """A particle pool has no room for the particles asked for."""


class OutputError(FxError, OSError):
    """An output file cannot be written where or in the format asked for."""


class ClusterError(FxError, ConnectionError):
    """A sweep's distributed engine is missing or its cluster cannot be reached."""
