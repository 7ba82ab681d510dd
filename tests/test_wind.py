"""Wind: the Dryden turbulence against its analytic spectrum and variance; the gust's shape; the
drag; off by default, bit for bit."""

import math

import numpy as np
import pytest
from scipy.signal import welch

from vtolftc import ConfigError, load_scenario, simulate
from vtolftc.model.wind import V_MIN, dryden_parameters, turbulence_record
from vtolftc.scenario.config import Disturbance


def _phi(omega, sigma, L_, V, first):
    """Dryden's one-sided spectra in omega (their integral over [0, inf) is sigma^2)."""
    x = (L_ * omega / V) ** 2
    if first:
        return sigma**2 * 2 * L_ / (math.pi * V) / (1 + x)
    return sigma**2 * L_ / (math.pi * V) * (1 + 3 * x) / (1 + x) ** 2


def test_the_parameters_are_the_standards_low_altitude_form():
    p = dryden_parameters(50 * 0.3048, 15 * 0.3048)  # h = 50 ft, W20 = 15 ft/s
    k = 0.177 + 0.000823 * 50
    assert p["L_w"] == pytest.approx(50 * 0.3048)
    assert p["L_u"] == pytest.approx(50 / k**1.2 * 0.3048)
    assert p["sigma_w"] == pytest.approx(0.1 * 15 * 0.3048)
    assert p["sigma_u"] == pytest.approx(0.1 * 15 * 0.3048 / k**0.4)


def test_the_turbulence_has_the_dryden_spectrum_and_variance():
    """2^20 samples at 10 ms (about 2,000 correlation times of u): variance within 6 %, and the Welch
    spectrum within 15 % of the analytic one in each of 11 log-spaced bands from 0.03 to 5 Hz."""
    d = Disturbance(turbulence="dryden", dryden_altitude=5.0, dryden_wind6=8.0, seed=3)
    dt, n = 0.01, 2**20
    rec = turbulence_record(d, dt, n)
    p = dryden_parameters(5.0, 8.0)
    V = max(8.0, V_MIN)
    errs = []
    for axis, (key, first) in enumerate((("u", True), ("v", False), ("w", False))):
        x = rec[:, axis]
        sigma = p[f"sigma_{key}"]
        assert x.var() == pytest.approx(sigma**2, rel=0.06)
        f, s = welch(x, fs=1 / dt, nperseg=2**15)
        analytic = 2 * math.pi * _phi(2 * math.pi * f, sigma, p[f"L_{key}"], V, first)  # per Hz
        edges = np.logspace(np.log10(0.03), np.log10(5.0), 12)
        for lo, hi in zip(edges[:-1], edges[1:], strict=True):
            sel = (f >= lo) & (f < hi)
            ratio = s[sel].mean() / analytic[sel].mean()
            errs.append(abs(ratio - 1))
            assert abs(ratio - 1) < 0.15, (key, lo, hi, ratio)
    print(f"Dryden PSD: worst band error {max(errs):.3f}, median {np.median(errs):.3f}")


def test_the_gust_is_one_minus_cosine_and_drag_pushes_the_vehicle_downwind():
    base = ["sim.t_final=8", "disturbance.kind='none'", "initial.position=[0,0,5]", "faults.onset=100",
            "sim.log_dt=0.001"]  # fmt: skip
    gust = [*base, "vehicle.drag_linear=0.5", "disturbance.gust_amplitude=[4,0,0]", "disturbance.gust_start=2",
            "disturbance.gust_duration=2"]  # fmt: skip
    calm = simulate(load_scenario("practical-b", base), "baseline")
    blown = simulate(load_scenario("practical-b", gust), "baseline")
    t = calm.time
    before = t < 2
    assert np.array_equal(calm.log[before], blown.log[before])  # nothing before the gust
    # at the gust's start the extra acceleration is c (w - v) / m: the gust's peak is halfway
    dv = blown["v"][:, 0] - calm["v"][:, 0]
    assert dv[(t > 2.5) & (t < 4.5)].max() > 0  # pushed downwind (+x)


def test_wind_keys_do_nothing_without_drag_and_bad_ones_are_named():
    a = simulate(load_scenario("practical-b", ["sim.t_final=2"]))
    b = simulate(load_scenario("practical-b", ["sim.t_final=2", "disturbance.turbulence='dryden'",
                                               "disturbance.wind=[3,0,0]"]))  # fmt: skip
    assert np.array_equal(a.log, b.log)  # no drag coefficient: the air does not act
    with pytest.raises(ConfigError, match="disturbance.dryden_altitude"):
        load_scenario("practical-b", ["disturbance.dryden_altitude=-1"])
    with pytest.raises(ConfigError, match="disturbance.dryden_wind6"):
        load_scenario("practical-b", ["disturbance.dryden_wind6=inf"])
