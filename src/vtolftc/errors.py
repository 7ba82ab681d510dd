"""Exceptions and warnings of the package. Each exception subclasses a built-in so callers may catch either.

``VtolftcError`` is the base of every error raised on purpose; the command line prints its
message on one line and exits with status 2 (``vtolftc.cli`` lists every exit status).
"""

from __future__ import annotations

QUOTE_MAX = 80  # characters of a value quoted in an error message


def quote(value: object, limit: int = QUOTE_MAX) -> str:
    """``repr(value)``, cut short (with its full length said) when longer than ``limit``."""
    try:
        text = repr(value)
    except Exception:  # a value whose repr fails is still named
        text = f"<{type(value).__name__}>"
    if len(text) <= limit:
        return text
    return f"{text[: limit - 3]}... ({len(text):,} characters)"


class VtolftcError(Exception):
    """Base of every error this package raises on purpose."""


class ConfigError(VtolftcError, ValueError):
    """A scenario or parameter value that is not allowed.

    The message names the key, the value (quoted, cut short if long) and what is allowed, in one line.
    """

    def __init__(self, field: str, value: object, allowed: str):
        self.field = field
        self.value = value
        self.allowed = allowed
        super().__init__(f"{field} = {quote(value)}: {allowed}")


class ConfigTypeError(ConfigError, TypeError):
    """An argument of the Python API of the wrong type (also a ``TypeError``)."""


class UsageError(VtolftcError, ValueError):
    """A command line used in a way it does not allow (a missing argument, ...); the message says how."""


class ScenarioNotFound(VtolftcError, FileNotFoundError):
    """A scenario name that is neither a preset nor a readable TOML file."""


class OutputError(VtolftcError, OSError):
    """An output folder that cannot be used: not a folder, not writable, or busy."""


class VtolftcWarning(UserWarning):
    """Base of the package's warnings; the command line prints each on one line."""


class ScenarioWarning(VtolftcWarning):
    """A scenario that is legal but almost surely not what was meant (a fault after t_final, ...)."""


class CacheWarning(VtolftcWarning):
    """Compiled code cannot be kept on disk: every process compiles again."""
