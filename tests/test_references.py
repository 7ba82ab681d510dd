"""Analytic reference derivatives against finite differences of the reference itself."""

import numpy as np
from numpy.testing import assert_allclose

from vtolftc import load_scenario
from vtolftc.model.references import reference_of
from vtolftc.sim import records as L
from vtolftc.sim.packing import pack_reference

COMPILED_LOOP = False  # small kernels of their own only: run while another worker compiles the loop (conftest)


def _check(ref):
    h = 1e-4
    for t in (0.0, 1.3, 7.7):
        r0, rp, rm = reference_of(ref, t), reference_of(ref, t + h), reference_of(ref, t - h)
        for lo, hi in ((L.RO_P, L.RO_V), (L.RO_V, L.RO_A), (L.RO_A, L.RO_J), (L.RO_J, L.RO_S)):
            num = (rp[lo : lo + 3] - rm[lo : lo + 3]) / (2 * h)
            assert_allclose(r0[hi : hi + 3], num, rtol=1e-6, atol=1e-7)
        assert_allclose(r0[L.RO_PSI_D], (rp[L.RO_PSI] - rm[L.RO_PSI]) / (2 * h), atol=1e-9)


def test_circle_figure8_hover_derivatives():
    for extra in (
        ["reference.kind='circle'", "reference.rate=0.7", "reference.phase=0.3", "reference.centre=[1,2]"],
        ["reference.kind='figure8'", "reference.rate=0.9", "reference.amplitude=[3,1.5]"],
        ["reference.kind='hover'", "reference.yaw='ramp'", "reference.yaw_rate=0.4"],
    ):
        ref = pack_reference(load_scenario("paper-a", extra).reference)
        _check(ref)
    fig8 = pack_reference(
        load_scenario("paper-a", ["reference.kind='figure8'", "reference.amplitude=[3,1.5]"]).reference
    )
    assert np.ptp([reference_of(fig8, t)[L.RO_P + 1] for t in np.linspace(0, 40, 400)]) > 2.5  # it moves
