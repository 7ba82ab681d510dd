"""The declaration of a scenario key: how it is read, what it may be, what it means.

A section record (``vtolftc.scenario.config``) and a control law (``vtolftc.control``) declare their keys
alike, each as a dataclass field made by ``key(default, kind, ...)``, so that an unknown key, a
wrong type or a value out of range is reported the same way wherever the key is declared:
``ConfigError(key, value, allowed)``.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field, fields
from typing import Any, ClassVar

import numpy as np

from ..errors import ConfigError
from .expressions import parse_terms
from .records import MAX_ROTORS

SQRT3_3 = math.sqrt(3.0) / 3.0


# ---- declarative fields ------------------------------------------------------------


def _num(key: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, numbers.Real):
        raise ConfigError(key, v, "a number")
    v = float(v)
    if not math.isfinite(v):
        raise ConfigError(key, v, "a finite number")
    return v


def _is_list(v: Any) -> bool:
    """A TOML array, or the tuple (or 1-D array) a record holds it as."""
    return isinstance(v, (list, tuple)) or (isinstance(v, np.ndarray) and v.ndim == 1)


def _vec(key: str, v: Any, n: int) -> tuple[float, ...]:
    if not _is_list(v) or len(v) != n:
        raise ConfigError(key, v, f"a list of {n} numbers")
    return tuple(_num(f"{key}[{i}]", x) for i, x in enumerate(v))


def _signal_list(key: str, v: Any, n: int, per_rotor: bool = False) -> tuple:
    if n == 1 and not per_rotor:
        if _is_list(v):
            raise ConfigError(key, v, "one number or expression in t")
        parse_terms(v, key)
        return v
    if not _is_list(v) or len(v) != n:
        raise ConfigError(key, v, f"a list of {n} numbers or expressions in t")
    for i, x in enumerate(v):
        parse_terms(x, f"{key}[{i}]")
    return tuple(v)


@dataclass(frozen=True)
class Spec:
    """One key: how to read it and what it may be."""

    # float | vec2 | vec3 | inertia | choice | signal | signal3 | text, or one entry per rotor (1 to
    # MAX_ROTORS of them; Scenario checks the number against the vehicle's): rotor_values (numbers),
    # rotor_onsets (numbers, or [] for all at faults.onset), rotor_choices, rotor_signals, rows3 (lists of 3)
    kind: str
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = True
    hi_open: bool = True
    choices: tuple[str, ...] = ()
    doc: str = ""
    why: str = ""

    def read(self, key: str, v: Any) -> Any:
        if self.kind == "float":
            x = _num(key, v)
            self._range(key, x)
            return x
        if (self.kind.startswith("rotor_") or self.kind == "rows3") and _is_list(v) and len(v) == 0:
            return ()  # a per-rotor key: nothing on any rotor (rotor_onsets: every rotor at faults.onset); rows3: none
        if self.kind.startswith("rotor_") or self.kind == "rows3":
            if not _is_list(v) or not 1 <= len(v) <= MAX_ROTORS:
                raise ConfigError(key, v, f"a list of one entry per rotor (up to {MAX_ROTORS}), or [] for none")
        if self.kind == "rotor_choices":
            for i, x in enumerate(v):
                if not isinstance(x, str) or x not in self.choices:
                    raise ConfigError(f"{key}[{i}]", x, "one of " + ", ".join(repr(c) for c in self.choices))
            return tuple(v)
        if self.kind == "rows3":
            rows = tuple(_vec(f"{key}[{i}]", r, 3) for i, r in enumerate(v))
            for i, r in enumerate(rows):
                for c, x in enumerate(r):
                    self._range(f"{key}[{i}][{c}]", x)
            return rows
        if self.kind in ("vec2", "vec3", "vec4w", "rotor_values", "rotor_onsets"):
            xs = _vec(key, v, int(self.kind[3]) if self.kind.startswith("vec") else len(v))
            for i, x in enumerate(xs):
                self._range(f"{key}[{i}]", x)
            return xs
        if self.kind == "rotor_signals":
            return _signal_list(key, v, len(v), per_rotor=True)
        if self.kind == "inertia_opt" and _is_list(v) and len(v) == 0:
            return ()  # the plant's
        if self.kind in ("inertia", "inertia_opt"):
            return _inertia(key, v)
        if self.kind == "choice":
            if not isinstance(v, str) or v not in self.choices:
                raise ConfigError(key, v, "one of " + ", ".join(repr(c) for c in self.choices))
            return v
        if self.kind == "text":
            if not isinstance(v, str):
                raise ConfigError(key, v, "a string")
            return v
        if self.kind.startswith("signal"):
            n = int(self.kind[6:] or 1)
            return _signal_list(key, v, n)
        raise AssertionError(self.kind)  # pragma: no cover - schema bug, not user input

    def allowed(self) -> str:
        """What the key allows, in words (empty where any value of its kind is allowed)."""
        if self.choices:
            return "one of " + ", ".join(repr(c) for c in self.choices)
        if self.lo is None and self.hi is None:
            return ""
        lo = "-inf" if self.lo is None else f"{self.lo:g}"
        hi = "inf" if self.hi is None else f"{self.hi:g}"
        left = "(" if self.lo_open or self.lo is None else "["
        right = ")" if self.hi_open or self.hi is None else "]"
        return f"in {left}{lo}, {hi}{right}" + (f" ({self.why})" if self.why else "")

    def _range(self, key: str, x: float) -> None:
        bad_lo = self.lo is not None and (x <= self.lo if self.lo_open else x < self.lo)
        bad_hi = self.hi is not None and (x >= self.hi if self.hi_open else x > self.hi)
        if bad_lo or bad_hi:
            raise ConfigError(key, x, f"a number {self.allowed()}")


INERTIA_RANGE = (1e-8, 1e3)  # kg m^2: principal moments from a gram-scale micro drone to a heavy lifter


def _inertia(key: str, v: Any) -> tuple[tuple[float, ...], ...]:
    if _is_list(v) and len(v) == 3 and all(not _is_list(r) for r in v):
        d = _vec(key, v, 3)
        mat = np.diag(d)
    elif _is_list(v) and len(v) == 3 and all(_is_list(r) and len(r) == 3 for r in v):
        mat = np.array([_vec(f"{key}[{i}]", r, 3) for i, r in enumerate(v)])
    else:
        raise ConfigError(key, v, "3 numbers (diagonal) or a 3x3 list of lists, in kg m^2")
    if not np.allclose(mat, mat.T, rtol=0, atol=1e-12 * max(1.0, np.abs(mat).max())):
        raise ConfigError(key, v, "a symmetric matrix")
    eig = np.linalg.eigvalsh(mat)
    if eig.min() <= 0.0:
        raise ConfigError(key, v, "a positive definite matrix (every eigenvalue > 0)")
    lo, hi = INERTIA_RANGE
    if eig.min() < lo or eig.max() > hi:
        raise ConfigError(
            key, v, f"principal moments in [{lo:g}, {hi:g}] kg m^2 (a vehicle from micro drone to heavy lifter)"
        )
    return tuple(tuple(float(x) for x in row) for row in mat)


def key(default, kind, **kw):
    """A dataclass field for a key of kind ``kind`` (see ``Spec``) with its default, range and doc."""
    return field(default=default, metadata={"spec": Spec(kind, **kw)})


class Section:
    """A section record validates every field on construction (``Vehicle(mass=-1)`` raises).

    Values are normalised as the TOML reader does (lists become tuples), so a record built in
    Python, one changed with ``dataclasses.replace`` and one read from a file are alike.
    """

    section: ClassVar[str] = ""

    def __post_init__(self):
        for f in fields(self):
            value = f.metadata["spec"].read(f"{self.section}.{f.name}", getattr(self, f.name))
            object.__setattr__(self, f.name, value)
