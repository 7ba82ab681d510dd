"""The controllers a run can name, and what each one outputs.

A controller here is a compiled step law plus a rule that turns the scenario's ``[controller]``
section into that law's parameters. Every law writes the same controller output record
(``vtolftc.layout.CO_*``) and declares its cascade level: ``"wrench"`` means it outputs the
desired thrust T_n and body torque tau_n (``CO_T``, ``CO_TAU``), which the actuator stage (8)-(9),
(12)-(14) then faults; the loop reads only those and ``CO_FLAG``.

Adding a controller (checklist):
1. write its step function ``law_step(x, t, ref, veh, cp, cs, h, wk, vw, out)`` over the flat arrays
   of ``vtolftc.layout`` (no I/O, no globals), writing at least ``CO_T``, ``CO_TAU``, ``CO_FLAG``;
2. give its parameters indices in ``layout`` (``C_*``) and pack them in ``simulate.pack_controller``;
3. give it a code in ``LAW_CODES`` and a branch in ``vtolftc.simulate._control``;
4. add a ``ControllerSpec`` here; ``tests/test_controllers.py`` flies every entry.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

LAW_RFTC = 0
LAW_SE3 = 1
LAW_INDI = 2
LAW_PID = 3
LAW_CODES = {"rftc": LAW_RFTC, "se3": LAW_SE3, "indi": LAW_INDI, "pid": LAW_PID}


@dataclass(frozen=True)
class ControllerSpec:
    name: str
    law: str  # a key of LAW_CODES: the compiled law it flies
    output_level: str  # the cascade level of its output: "wrench" (thrust and body torque)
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
    "se3": ControllerSpec(
        "se3",
        "se3",
        "wrench",
        "geometric tracking on SE(3) (Lee, Leok, McClamroch 2010), as RotorPy's SE3Control; no fault tolerance",
        lambda c: c,
    ),
    "indi": ControllerSpec(
        "indi",
        "indi",
        "wrench",
        "incremental nonlinear dynamic inversion of the torque (Smeur et al. 2016) over the SE(3) outer loops",
        lambda c: c,
    ),
    "pid": ControllerSpec(
        "pid",
        "pid",
        "wrench",
        "PX4-style cascade: position P, velocity PI with anti-windup, tilt-priority attitude P, rate PI",
        lambda c: c,
    ),
}


def spec(name: str) -> ControllerSpec:
    """The registered controller ``name`` (ConfigError naming the known ones otherwise)."""
    from ..errors import ConfigError

    if not isinstance(name, str) or name not in CONTROLLERS:
        raise ConfigError("--controller", name, "one of " + ", ".join(repr(k) for k in CONTROLLERS))
    return CONTROLLERS[name]


def controller_params(name: str, section):
    """The ``[controller]`` section as the named controller flies it."""
    return spec(name).params(section)
