"""The compiled side of a controller written in Python (``vtolftc.sim.callback``).

The simulator stops before each control step, gives the user's ``step`` the state the law would see
(the measured one with ``[sensors]``) and the reference, and writes the command it returns into this
law's state (``CS_EXT_*``); the loop's control step then applies it as any law's output, through
the same allocation, rotor stage, faults, log and statistics. It is not a controller a scenario can
name (``Law.selectable`` is False): ``simulate(scenario, controller=obj)`` flies it.
"""

from __future__ import annotations

from .._jit import kernel
from ..base import records as L
from .law import Law

PARAMS = L.law_params()  # none
STATE = L.law_state()
CS_EXT_T = STATE.field(1)  # the thrust the Python controller returned [N]
CS_EXT_TAU = STATE.field(3)  # its body torque [N m]


@kernel
def external_step(x, t, ref, veh, cp, cs, h, wk, vw, out):
    """The command held in ``cs`` as the law's output (arguments as ``rftc_step``; only ``cs`` read)."""
    for i in range(L.N_COUT):
        out[i] = 0.0
    out[L.CO_T] = cs[CS_EXT_T]
    for i in range(3):
        out[L.CO_TAU + i] = cs[CS_EXT_TAU + i]


def pack(c, cp, ctx) -> None:
    """No parameters: the Python controller holds its own."""


LAW = Law(
    name="python",
    description="a controller written in Python, flown by simulate(scenario, controller=obj)",
    step=external_step,
    params=PARAMS,
    state=STATE,
    keys={},
    pack=pack,
    selectable=False,
)
