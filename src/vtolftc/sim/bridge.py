"""One control period of a Python controller's run in one compiled call (``vtolftc.sim.callback``).

A run flown by a controller written in Python enters compiled code once per control period. Called
with the loop's 15 arrays and its 21 scratch arrays, numba's dispatcher would type and unbox 37
arguments at every call (a tuple of arrays is typed in Python: about 3 us a call, more than the
plant's step). Here the arrays are handed over once, as a table of their addresses and shapes
(``address_table``, ``sim.addresses``), and ``period`` rebuilds them in compiled code from the table
(``numba.carray``: no copy, no allocation), so a call passes two arrays and five numbers.

``period(tab, k_stop, thrust, tx, ty, tz, io)``: the user's command into the law's state
(``control.external``), the loop's steps up to ``k_stop`` (``loop.run_steps``, the very steps every run
takes), then what the user is shown at the next control step into ``io`` (``IO_*``): the state the
law would be given (``loop.control_measurement``), the reference there, and its time. ``io`` is an
argument, not in the table, so that the caller can hand a fresh buffer to any call (``callback.fly``
does when its user kept the arrays of the last one). Returns the
loop's exit status, or ``NOT_FINITE`` (and nothing is done) when the command is not finite;
``k_stop < 0`` only fills ``io`` (the first step's).

The table's arrays must outlive every call that reads it: ``callback.fly`` holds them for the run.
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import allocating
from ..base import records as L
from ..control.external import CS_EXT_T, CS_EXT_TAU
from ..model.dynamics import stage_time
from . import addresses
from .addresses import block, int_vector, matrix, vector
from .loop import control_measurement, run_steps

NOT_FINITE = -2  # not a loop status (EXIT_*): the command was not finite; nothing was done

# io: what a Python controller is shown at a control step
IO_X = 0  # the state the law would be given (N_X,)
IO_REF = L.N_X  # the reference at t (N_REFOUT,)
IO_T = IO_REF + L.N_REFOUT  # t [s]
N_IO = IO_T + 1

# the table's arrays, in order: loop_args (x ... lp), the scratch of make_scratch; their ndim
LOOP_NDIM = (1, 1, 1, 1, 1, 1, 1, 2, 1, 1, 1, 1, 2, 1, 1)
SCRATCH_NDIM = (2, 1, 2, 2, 2, 2, 1, 1, 3, 2, 1, 1, 1, 1, 1, 1, 1, 1, 2, 1, 1)
START = 8  # the one int64 array: the signal bank's start indices
NDIM = LOOP_NDIM + SCRATCH_NDIM


def address_table(loop_args: tuple, scratch: tuple) -> np.ndarray:
    """The table ``period`` reads (``addresses.table``): the loop's arguments and its scratch."""
    return addresses.table(tuple(loop_args) + tuple(scratch), NDIM, int64_at=(START,))


@allocating
def period(tab, k_stop, thrust, tx, ty, tz, io):
    """See the module's docstring. ``tab``: ``address_table``'s; ``io``: (N_IO,) float64, written."""
    x = vector(tab, 0)
    sim = vector(tab, 1)
    veh = vector(tab, 2)
    cveh = vector(tab, 3)
    ref = vector(tab, 4)
    cp = vector(tab, 5)
    cs = vector(tab, 6)
    terms = matrix(tab, 7)
    start = int_vector(tab, 8)
    onset = vector(tab, 9)
    since = vector(tab, 10)
    rf = vector(tab, 11)
    log = matrix(tab, 12)
    stats = vector(tab, 13)
    lp = vector(tab, 14)
    if k_stop >= 0:
        if not (math.isfinite(thrust) and math.isfinite(tx) and math.isfinite(ty) and math.isfinite(tz)):
            return NOT_FINITE
        cs[CS_EXT_T] = thrust
        cs[CS_EXT_TAU] = tx
        cs[CS_EXT_TAU + 1] = ty
        cs[CS_EXT_TAU + 2] = tz
        scratch = (matrix(tab, 15), vector(tab, 16), matrix(tab, 17), matrix(tab, 18), matrix(tab, 19), matrix(tab, 20),
                   vector(tab, 21), vector(tab, 22), block(tab, 23), matrix(tab, 24), vector(tab, 25), vector(tab, 26),
                   vector(tab, 27), vector(tab, 28), vector(tab, 29), vector(tab, 30), vector(tab, 31), vector(tab, 32),
                   matrix(tab, 33), vector(tab, 34), vector(tab, 35))  # loop.make_scratch's, in its order (SCRATCH_NDIM)  # fmt: skip
        status = run_steps(x, sim, veh, cveh, ref, cp, cs, terms, start, onset, since, rf, log, stats, lp, k_stop,
                           scratch)  # fmt: skip
    else:
        status = int(lp[L.LOOP_STATUS])
    control_measurement(x, sim, lp, io[IO_X : IO_X + L.N_X])
    for i in range(L.N_REFOUT):
        io[IO_REF + i] = lp[L.LOOP_REFOUT + i]
    io[IO_T] = stage_time(int(lp[L.LOOP_K]), sim[L.SIM_DT], 0)
    return status
