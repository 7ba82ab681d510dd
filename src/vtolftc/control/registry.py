"""The registry: the laws a run can fly (``LAW_MODULES``, one line each) and all that is derived from it.

Everything about a law is declared in its own module (``vtolftc.control.law`` has the checklist
for a new one). From ``LAWS`` come the named controllers (``CONTROLLERS``: each law under its own
name, and its variants, e.g. ``baseline``), the ``[controller]`` keys, the sizes of the parameter
and state arrays (``N_CTRL``, ``N_CSTATE``) and the two compiled dispatches the loop calls:

* ``control_step(x, t, ref, veh, cp, cs, h, wk, vw, out)``: the step of the law whose code is
  ``cp[C_KIND]`` (its place in ``LAWS``);
* ``allocated(cp, cs, veh, h, unallocated)``: that law's ``allocated`` hook, if it has one.

Both are generated from ``LAWS`` as source text compiled under this file's name, so that numba
caches them with the package (``vtolftc._jit``: the cache is keyed on the package's source,
this list included).
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass

import numpy as np

from .._jit import kernel
from ..base import records as L
from .law import Law, PackContext

# The modules of vtolftc.control that declare a law (``LAW = Law(...)``), in the order of their codes.
LAW_MODULES = (
    "rftc",
    "se3",
    "indi",
    "pid",
    "l1",
    "ftc",
    "external",
)

LAWS: tuple[Law, ...] = tuple(importlib.import_module(f"{__package__}.{m}").LAW for m in LAW_MODULES)

LAW_CODES = {law.name: code for code, law in enumerate(LAWS)}
N_CTRL = max(law.params.size for law in LAWS)  # length of every parameter array the loop gets
N_CSTATE = max(max(law.state.size for law in LAWS), 1)  # length of every state array


@dataclass(frozen=True)
class ControllerSpec:
    """A named controller: the law it flies and the ``[controller]`` record it flies it with."""

    name: str
    law: str  # a key of LAW_CODES: the compiled law it flies
    output_level: str  # the cascade level of its output: "wrench" (thrust and body torque)
    description: str
    params: object  # Controller section -> Controller section for this controller


def _same(c):
    return c


def _controllers() -> dict[str, ControllerSpec]:
    out: dict[str, ControllerSpec] = {}
    for law in (law for law in LAWS if law.selectable):
        named = [(law.name, law.description, _same)] + [(v.name, v.description, v.section) for v in law.variants]
        for name, description, section in named:
            if name in out:
                raise ValueError(f"controller name {name!r} is declared twice (laws {out[name].law!r}, {law.name!r})")
            out[name] = ControllerSpec(name, law.name, law.output_level, description, section)
    return out


CONTROLLERS: dict[str, ControllerSpec] = _controllers()


def controller_keys() -> dict:
    """Every law's ``[controller]`` keys, in the order of ``LAWS`` (a name declared twice is refused)."""
    out: dict = {}
    for law in LAWS:
        for name, fld in law.keys.items():
            if name in out:
                raise ValueError(f"controller key {name!r} is declared by two laws (the second: {law.name!r})")
            out[name] = fld
    return out


def spec(name: str) -> ControllerSpec:
    """The registered controller ``name`` (ConfigError naming the known ones otherwise)."""
    from ..errors import ConfigError

    if not isinstance(name, str) or name not in CONTROLLERS:
        raise ConfigError("--controller", name, "one of " + ", ".join(repr(k) for k in CONTROLLERS))
    return CONTROLLERS[name]


def law(name: str) -> Law:
    """The law the controller ``name`` flies."""
    return LAWS[LAW_CODES[spec(name).law]]


def controller_params(name: str, section):
    """The ``[controller]`` section as the named controller flies it, ``name`` recorded in it
    (``controller.name``). Only the name differs from ``params``' record, and it is a registered
    one, so the record is not validated again (a campaign makes thousands)."""
    import copy

    c = spec(name).params(section)
    if c.name == name:
        return c
    c = copy.copy(c)
    object.__setattr__(c, "name", name)
    return c


def pack_controller(c, control_dt: float, vehicle, actuators=None, law: str = "rftc",
                    measurement_delay: float = 0.0) -> np.ndarray:
    """The ``[controller]`` record ``c`` as the parameters (N_CTRL,) of the compiled law ``law``
    for a control period ``control_dt`` [s], the vehicle the law knows (``Scenario.model_vehicle``) and
    the age of the state it is given (``Scenario.measurement_delay``)."""
    cp = np.zeros(N_CTRL)
    cp[L.C_KIND] = LAW_CODES[law]
    cp[L.C_UCZ_STOP] = 0.0
    cp[L.C_BARRIER_STOP] = 1.0
    LAWS[LAW_CODES[law]].pack(c, cp, PackContext(control_dt, vehicle, actuators, measurement_delay))
    return cp


# ---- the dispatches, generated from LAWS ---------------------------------------------------


def _dispatch_source() -> str:
    lines = ["def control_step(x, t, ref, veh, cp, cs, h, wk, vw, out):", "    kind = int(cp[C_KIND])"]
    for code in range(len(LAWS)):
        lines.append(f"    {'if' if code == 0 else 'elif'} kind == {code}:")
        lines.append(f"        step_{code}(x, t, ref, veh, cp, cs, h, wk, vw, out)")
    lines += ["", "", "def allocated(cp, cs, veh, h, unallocated):", "    kind = int(cp[C_KIND])"]
    hooked = [code for code, law in enumerate(LAWS) if law.allocated is not None]
    for i, code in enumerate(hooked):
        lines.append(f"    {'if' if i == 0 else 'elif'} kind == {code}:")
        lines.append(f"        allocated_{code}(cs, veh, h, unallocated)")
    if not hooked:
        lines.append("    return")
    return "\n".join(lines) + "\n"


def _dispatches():
    scope = {"C_KIND": L.C_KIND, "__name__": __name__}
    for code, lw in enumerate(LAWS):
        scope[f"step_{code}"] = lw.step
        if lw.allocated is not None:
            scope[f"allocated_{code}"] = lw.allocated
    exec(compile(_dispatch_source(), __file__, "exec"), scope)  # noqa: S102 - our own generated source
    return kernel(scope["control_step"]), kernel(scope["allocated"])


control_step, allocated = _dispatches()
control_step.__doc__ = "The step of the law ``cp[C_KIND]`` (see the module's docstring)."
allocated.__doc__ = "The ``allocated`` hook of the law ``cp[C_KIND]``, if it has one."
