"""Exception types shared by the library, the CLI and (later) the Gymnasium env.

Every error carries a one-line message that names the file or field at fault,
so the CLI can print it verbatim and exit with status 2.
"""


class CpvtError(Exception):
    """Base class of all cpvt_env errors."""


class ConfigError(CpvtError, ValueError):
    """A configuration file or value is invalid (unknown/missing key, bad value)."""


class InputError(CpvtError, ValueError):
    """A user argument (speed, time step, name) is invalid."""


class SimulationError(CpvtError, RuntimeError):
    """The time integration failed: numerical blow-up or a non-converged iteration."""


def first_line(exc: BaseException) -> str:
    """The first line of ``exc``'s message, or its type's name when it has none: what a
    one-line refusal prints of an error raised below it."""
    text = str(exc)
    return text.splitlines()[0] if text.strip() else type(exc).__name__
