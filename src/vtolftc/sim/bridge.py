"""One control period of a Python controller's run in one compiled call (``vtolftc.sim.callback``).

A run flown by a controller written in Python enters compiled code once per control period. Called
with the loop's 15 arrays and its 20 scratch arrays, numba's dispatcher would type and unbox 36
arguments at every call (a tuple of arrays is typed in Python: about 3 us a call, more than the
plant's step). Here the arrays are handed over once, as a table of their addresses and shapes
(``address_table``, ``sim.addresses``), and ``period`` rebuilds them in compiled code from the table
(``numba.carray``: no copy, no allocation), so a call passes one array and five numbers.

``period(tab, k_stop, thrust, tx, ty, tz)``: the user's command into the law's state
(``control.external``), the loop's steps up to ``k_stop`` (``loop.run_steps``, the very steps every run
takes), then what the user is shown at the next control step into ``io`` (``IO_*``): the state the
law would be given (``loop.control_measurement``), the reference there, and its time. Returns the
loop's exit status, or ``NOT_FINITE`` (and nothing is done) when the command is not finite;
``k_stop < 0`` only fills ``io`` (the first step's).

The table's arrays must outlive every call that reads it: ``callback.fly`` holds them for the run.
"""

from __future__ import annotations

import math

import numpy as np
from numba import carray

from .._jit import allocating
from ..base import records as L
from ..control.external import CS_EXT_T, CS_EXT_TAU
from ..model.dynamics import stage_time
from . import addresses
from .addresses import WIDTH, f64_at, i64_at
from .loop import control_measurement, run_steps

NOT_FINITE = -2  # not a loop status (EXIT_*): the command was not finite; nothing was done

# io: what a Python controller is shown at a control step
IO_X = 0  # the state the law would be given (N_X,)
IO_REF = L.N_X  # the reference at t (N_REFOUT,)
IO_T = IO_REF + L.N_REFOUT  # t [s]
N_IO = IO_T + 1

# the table's arrays, in order: loop_args (x ... lp), the scratch of make_scratch, io; their ndim
LOOP_NDIM = (1, 1, 1, 1, 1, 1, 1, 2, 1, 1, 1, 1, 2, 1, 1)
SCRATCH_NDIM = (2, 1, 2, 2, 2, 2, 1, 1, 3, 2, 1, 1, 1, 1, 1, 1, 1, 1, 2, 1)
START = 8  # the one int64 array: the signal bank's start indices
NDIM = LOOP_NDIM + SCRATCH_NDIM + (1,)


def address_table(loop_args: tuple, scratch: tuple, io: np.ndarray) -> np.ndarray:
    """The table ``period`` reads (``addresses.table``): the loop's arguments, its scratch, ``io``."""
    return addresses.table(tuple(loop_args) + tuple(scratch) + (io,), NDIM, int64_at=(START,))


@allocating
def period(tab, k_stop, thrust, tx, ty, tz):
    """See the module's docstring. ``tab``: ``address_table``'s."""
    W = WIDTH
    x = carray(f64_at(tab[0 * W]), (tab[0 * W + 1],))
    sim = carray(f64_at(tab[1 * W]), (tab[1 * W + 1],))
    veh = carray(f64_at(tab[2 * W]), (tab[2 * W + 1],))
    cveh = carray(f64_at(tab[3 * W]), (tab[3 * W + 1],))
    ref = carray(f64_at(tab[4 * W]), (tab[4 * W + 1],))
    cp = carray(f64_at(tab[5 * W]), (tab[5 * W + 1],))
    cs = carray(f64_at(tab[6 * W]), (tab[6 * W + 1],))
    terms = carray(f64_at(tab[7 * W]), (tab[7 * W + 1], tab[7 * W + 2]))
    start = carray(i64_at(tab[8 * W]), (tab[8 * W + 1],))
    onset = carray(f64_at(tab[9 * W]), (tab[9 * W + 1],))
    since = carray(f64_at(tab[10 * W]), (tab[10 * W + 1],))
    rf = carray(f64_at(tab[11 * W]), (tab[11 * W + 1],))
    log = carray(f64_at(tab[12 * W]), (tab[12 * W + 1], tab[12 * W + 2]))
    stats = carray(f64_at(tab[13 * W]), (tab[13 * W + 1],))
    lp = carray(f64_at(tab[14 * W]), (tab[14 * W + 1],))
    io = carray(f64_at(tab[35 * W]), (tab[35 * W + 1],))
    if k_stop >= 0:
        if not (math.isfinite(thrust) and math.isfinite(tx) and math.isfinite(ty) and math.isfinite(tz)):
            return NOT_FINITE
        cs[CS_EXT_T] = thrust
        cs[CS_EXT_TAU] = tx
        cs[CS_EXT_TAU + 1] = ty
        cs[CS_EXT_TAU + 2] = tz
        scratch = (
            carray(f64_at(tab[15 * W]), (tab[15 * W + 1], tab[15 * W + 2])),
            carray(f64_at(tab[16 * W]), (tab[16 * W + 1],)),
            carray(f64_at(tab[17 * W]), (tab[17 * W + 1], tab[17 * W + 2])),
            carray(f64_at(tab[18 * W]), (tab[18 * W + 1], tab[18 * W + 2])),
            carray(f64_at(tab[19 * W]), (tab[19 * W + 1], tab[19 * W + 2])),
            carray(f64_at(tab[20 * W]), (tab[20 * W + 1], tab[20 * W + 2])),
            carray(f64_at(tab[21 * W]), (tab[21 * W + 1],)),
            carray(f64_at(tab[22 * W]), (tab[22 * W + 1],)),
            carray(f64_at(tab[23 * W]), (tab[23 * W + 1], tab[23 * W + 2], tab[23 * W + 3])),
            carray(f64_at(tab[24 * W]), (tab[24 * W + 1], tab[24 * W + 2])),
            carray(f64_at(tab[25 * W]), (tab[25 * W + 1],)),
            carray(f64_at(tab[26 * W]), (tab[26 * W + 1],)),
            carray(f64_at(tab[27 * W]), (tab[27 * W + 1],)),
            carray(f64_at(tab[28 * W]), (tab[28 * W + 1],)),
            carray(f64_at(tab[29 * W]), (tab[29 * W + 1],)),
            carray(f64_at(tab[30 * W]), (tab[30 * W + 1],)),
            carray(f64_at(tab[31 * W]), (tab[31 * W + 1],)),
            carray(f64_at(tab[32 * W]), (tab[32 * W + 1],)),
            carray(f64_at(tab[33 * W]), (tab[33 * W + 1], tab[33 * W + 2])),
            carray(f64_at(tab[34 * W]), (tab[34 * W + 1],)),
        )
        status = run_steps(x, sim, veh, cveh, ref, cp, cs, terms, start, onset, since, rf, log, stats, lp, k_stop,
                           scratch)  # fmt: skip
    else:
        status = int(lp[L.LOOP_STATUS])
    control_measurement(x, sim, lp, io[IO_X : IO_X + L.N_X])
    for i in range(L.N_REFOUT):
        io[IO_REF + i] = lp[L.LOOP_REFOUT + i]
    io[IO_T] = stage_time(int(lp[L.LOOP_K]), sim[L.SIM_DT], 0)
    return status
