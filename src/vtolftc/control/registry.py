"""The controllers a run can name, and what each one outputs.

A controller here is a compiled step law (``vtolftc.control.rftc.rftc_step`` is the first)
plus a rule that turns the scenario's ``[controller]`` section into that law's parameters.
Every controller declares its cascade level: ``"wrench"`` means it outputs the desired
thrust T_n and body torque tau_n, which the actuator stage (8)-(9), (12)-(14) then faults.

Adding a controller (checklist):
1. write its step function over the flat arrays of ``vtolftc.layout`` (no I/O, no globals);
2. give it a law code in ``LAW_CODES`` and a branch in ``vtolftc.simulate._control``;
3. add a ``ControllerSpec`` here; ``tests/test_controllers.py`` runs every entry.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

LAW_RFTC = 0
LAW_CODES = {"rftc": LAW_RFTC}


@dataclass(frozen=True)
class ControllerSpec:
    name: str
    law: str
    output_level: str
    description: str
    params: Callable  # Controller section -> Controller section for this law


def _baseline(c):
    # Fig. 5's comparison: the same hierarchical law without its fault-tolerant terms,
    # eps_bar = eps_bar_tau = 0 and rho_p = rho_a = 0 remove (23b), (23c), (28b), (28c).
    return replace(c, eps_bar=0.0, eps_bar_tau=0.0, rho_p=(0.0, 0.0, 0.0), rho_a=(0.0, 0.0, 0.0))


CONTROLLERS: dict[str, ControllerSpec] = {
    "rftc": ControllerSpec("rftc", "rftc", "wrench", "the paper's robust fault-tolerant law (20)-(28)", lambda c: c),
    "baseline": ControllerSpec(
        "baseline", "rftc", "wrench", "(20)-(28) without fault-tolerant terms (Fig. 5)", _baseline
    ),
}


def controller_params(name: str, section):
    """The ``[controller]`` section as the named controller flies it."""
    from ..errors import ConfigError

    if name not in CONTROLLERS:
        raise ConfigError("--controller", name, "one of " + ", ".join(repr(k) for k in CONTROLLERS))
    return CONTROLLERS[name].params(section)
