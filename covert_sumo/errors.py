"""Named exceptions. The CLI turns every ``CovertSumoError`` into one line on stderr, exit 2.

Any other exception is a bug: the CLI prints its traceback and exits 1 (see ``covert_sumo.cli``
and the README section "Errors and exit codes").
"""


class CovertSumoError(Exception):
    """Base class for user-facing errors (bad input, bad configuration)."""


class ConfigError(CovertSumoError, ValueError):
    """A parameter or configuration key is missing, unknown or out of range."""


class InputFileError(CovertSumoError, OSError):
    """An input file is missing, unreadable, or not in the expected format."""


class NetworkError(CovertSumoError, ValueError):
    """A road network is unusable (no drivable roads, disconnected, unknown edge)."""


class RouteError(CovertSumoError, ValueError):
    """A route is not in the network, not connected, or not drivable by the target."""


class OutputError(CovertSumoError, OSError):
    """An output file or folder cannot be written (under a regular file, no permission, ...)."""


class SimulationError(CovertSumoError, RuntimeError):
    """SUMO (or its TraCI connection) failed before the mission produced anything to keep."""
