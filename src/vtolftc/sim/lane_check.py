"""The lane form's check and measure: a law and the plant closed over a block (``closed_loop``), in lanes
or one run at a time through the package's scalar kernels, which the lanes equal to the bit (both call
``vtolftc.base.elementary``'s functions).

The lane form itself is written by ``vtolftc.flight.lanes`` into ``vtolftc.sim.lane_kernels``.
"""

from __future__ import annotations

import numpy as np

from ..base import records as L
from ..control import registry
from ..model import dynamics, references
from . import lane_kernels as lk
from .lane_kernels import LANES


def _law(name: str):
    return next(law for law in registry.LAWS if law.name == name)


def closed_loop(packed: list, law: str, steps: int, h: float, kernels: str = "lanes") -> tuple[np.ndarray, np.ndarray]:
    """The law ``law`` and the plant of every packed run (``vtolftc.sim.packing.pack_run``), closed for
    ``steps`` steps of ``h``: the reference at t, the law on the exact state, its wrench applied as it
    is (no rotor stage, faults or wind), one RK4 step. The check and the measure of the lane form,
    not an engine: ``kernels`` is ``"lanes"`` (the runs as the lanes of one block) or ``"scalar"`` (each
    alone through the package's own kernels). Returns the final states (N_X, runs) and the final law outputs (N_COUT, runs)."""
    n = len(packed)
    if not 1 <= n <= LANES:
        raise ValueError(f"packed: {n} runs; a block holds 1 to {LANES}")
    packed = list(packed) + [packed[-1]] * (LANES - n)  # a short block is filled with copies of its last run
    w = LANES

    def lanes_of(get, shape=()):
        return np.ascontiguousarray(np.stack([get(p) for p in packed], axis=-1)) if get else np.zeros((*shape, w))

    x, ref, cveh, veh = (lanes_of(lambda p, a=a: getattr(p, a)) for a in ("x", "ref", "cveh", "veh"))
    cp, cs = lanes_of(lambda p: p.cp), lanes_of(lambda p: p.cs.copy())
    out, refout = lanes_of(None, (L.N_COUT,)), lanes_of(None, (L.N_REFOUT,))
    wk, vw = lanes_of(None, (4, 3, 3)), lanes_of(None, (5, 3))  # as the loop's scratch (sim.loop.make_scratch)
    sig, wrench, rotor = lanes_of(None, (3, L.N_CH)), lanes_of(None, (3, 4)), lanes_of(None, (3, L.MAX_ROTORS))
    ks, xs, r_work, dist = lanes_of(None, (4, L.N_X)), lanes_of(None, (L.N_X,)), lanes_of(None, (3, 3)), lanes_of(None, (6,))
    hs = np.full(w, h)
    if kernels == "lanes":
        step = getattr(lk, f"{law}_step_block")
        flat = [a.reshape(-1) for a in (x, ref, cveh, veh, cp, cs, out, refout, wk, vw, sig, wrench, rotor, ks, xs,
                                         r_work, dist)]  # fmt: skip
        fx, fref, fcveh, fveh, fcp, fcs, fout, frefout, fwk, fvw, fsig, fwrench, frotor, fks, fxs, frw, fdist = flat
        for k in range(steps):
            t = np.full(w, k * h)
            lk.eval_reference_block(fref, t, frefout)
            step(fx, t, frefout, fcveh, fcp, fcs, hs, fwk, fvw, fout)
            wrench[:, 0] = out[L.CO_T]
            wrench[:, 1:4] = out[L.CO_TAU : L.CO_TAU + 3]
            lk.rk4_step_block(fx, hs, fveh, fsig, fwrench, frotor, fks, fxs, frw, fdist)
        return x[:, :n].copy(), out[:, :n].copy()
    if kernels != "scalar":
        raise ValueError(f"kernels: {kernels!r} is not one of 'lanes', 'scalar'")
    step, reference, rk4 = _law(law).step, references.eval_reference, dynamics.rk4_step
    x, cs = np.ascontiguousarray(x.T), np.ascontiguousarray(cs.T)
    out = np.zeros((w, L.N_COUT))
    for j, p in enumerate(packed[:n]):
        ro, wr = np.zeros(L.N_REFOUT), np.zeros((3, 4))
        scratch = (np.zeros((4, 3, 3)), np.zeros((5, 3)), np.zeros((3, L.N_CH)), np.zeros((3, L.MAX_ROTORS)),
                   np.zeros((4, L.N_X)), np.zeros(L.N_X), np.zeros((3, 3)), np.zeros(6))  # fmt: skip
        wk1, vw1, sig1, rot1, ks1, xs1, rw1, d1 = scratch
        for k in range(steps):
            t = k * h
            reference(p.ref, t, ro)
            step(x[j], t, ro, p.cveh, p.cp, cs[j], h, wk1, vw1, out[j])
            wr[:, 0] = out[j, L.CO_T]
            wr[:, 1:4] = out[j, L.CO_TAU : L.CO_TAU + 3]
            rk4(x[j], h, p.veh, sig1, wr, rot1, ks1, xs1, rw1, d1)
    return np.ascontiguousarray(x[:n].T), np.ascontiguousarray(out[:n].T)
