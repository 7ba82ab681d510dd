"""Exceptions of the package. Each subclasses a built-in so callers may catch either."""

from __future__ import annotations


class VtolftcError(Exception):
    """Base of every error this package raises on purpose."""


class ConfigError(VtolftcError, ValueError):
    """A scenario or parameter value that is not allowed.

    The message names the key, the value and what is allowed, in one line.
    """

    def __init__(self, field: str, value: object, allowed: str):
        self.field = field
        self.value = value
        self.allowed = allowed
        super().__init__(f"{field} = {value!r}: {allowed}")


class ScenarioNotFound(VtolftcError, FileNotFoundError):
    """A scenario name that is neither a preset nor a readable TOML file."""
