"""Safeguards, each by what it guarantees (tests/test_mutations.py removes each and names these)."""

import math

import numpy as np
import pytest

from vtolftc import Controller, Setpoint, load_scenario
from vtolftc.control import pid, rftc
from vtolftc.model.wind import turbulence_record
from vtolftc.scenario.sections import Disturbance
from vtolftc.sim import records as L


def _hover_state(p=(0.0, 0.0, 5.0)):
    return np.concatenate([p, np.zeros(3), [1.0, 0.0, 0.0, 0.0], np.zeros(3)])


def test_pid_does_not_integrate_while_its_thrust_vector_is_tilt_limited():
    """20 m to the side: the tilt limit holds the thrust vector, and the velocity integrator stays at
    zero (anti-windup); 0.2 m off, unlimited, it integrates."""
    scn = load_scenario("quad-rotor-fault")
    far, near = Controller(scn, "pid"), Controller(scn, "pid")
    x = _hover_state()
    for k in range(50):
        t = k * far.period
        far.step(t, x, Setpoint((20.0, 0.0, 5.0)))
        near.step(t, x, Setpoint((0.2, 0.0, 5.0)))
    assert np.all(far._cs[pid.CS_PID_VI : pid.CS_PID_VI + 3] == 0.0)
    assert near._cs[pid.CS_PID_VI] > 0.0


def test_pid_never_commands_a_tilt_beyond_its_limit():
    """Whatever the position error, the attitude command's tilt from vertical is at most pid_tilt_max."""
    scn = load_scenario("quad-rotor-fault", ["controller.pid_tilt_max=0.5"])
    ctrl = Controller(scn, "pid")
    x = _hover_state()
    for k, target in enumerate(((30.0, 0.0, 5.0), (0.0, -40.0, 5.0), (25.0, 25.0, 0.0))):
        cmd = ctrl.step(k * ctrl.period, x, Setpoint(target))
        phi, theta = cmd.diagnostics[L.CO_GC], cmd.diagnostics[L.CO_GC + 1]
        tilt = math.acos(math.cos(phi) * math.cos(theta))
        assert tilt <= 0.5 + 1e-9 and tilt > 0.49  # at the limit, not beyond it


def test_the_practical_laws_integrals_are_held_within_the_bounds_they_estimate():
    """A persistent 3 m position error and 0.3 rad attitude error: the position integral stops at
    rho_p,i + eps_bar g and the attitude integral at rho_a,i, and both get there."""
    scn = load_scenario("airframe-fault")
    c = scn.controller
    assert c.ki_p > 0.0 and c.ki_a > 0.0
    ctrl = Controller(scn, "rftc")
    x = _hover_state((3.0, -3.0, 2.0))
    x[6:10] = [math.cos(0.15), math.sin(0.15), 0.0, 0.0]  # 0.3 rad of roll
    for k in range(3_000):  # both reach their bounds within 1,000 steps here
        ctrl.step(k * ctrl.period, x, Setpoint((0.0, 0.0, 5.0)))
    ip = np.abs(ctrl._cs[rftc.CS_IP : rftc.CS_IP + 3])
    ia = np.abs(ctrl._cs[rftc.CS_IA : rftc.CS_IA + 3])
    lim_p = np.array(c.rho_p) + c.eps_bar * scn.vehicle.gravity
    assert np.all(ip <= lim_p * (1 + 1e-12)) and np.isclose(ip.max(), lim_p[np.argmax(ip)])
    assert np.all(ia <= np.array(c.rho_a) * (1 + 1e-12)) and np.isclose(ia[0], c.rho_a[0])


def test_campaign_run_i_is_drawn_from_numpys_generator_seeded_with_seed_and_i():
    """Run i's values come from numpy.random.default_rng([seed, i]) alone: anyone can redraw run i, it
    does not depend on the number of runs, and another seed gives other runs."""
    from vtolftc.studies.campaign import CampaignSpec, Vary

    def spec(seed, runs):
        v = Vary(key="faults.onset", index=None, kind="uniform", args=(10.0, 30.0))
        return CampaignSpec("t", "practical-a", {}, runs, seed, ("rftc",), 0.5, (), (v,), "")

    a, b, other = spec(7, 10), spec(7, 50), spec(8, 10)
    for i in (0, 3, 9):
        want = float(np.random.default_rng([7, i]).uniform(10.0, 30.0))
        assert a.params(i)["faults.onset"] == want == b.params(i)["faults.onset"]
        assert other.params(i)["faults.onset"] != want


@pytest.mark.parametrize("model", ["sensors", "turbulence"])
def test_the_noise_and_the_turbulence_follow_their_seeds(model):
    """The same seed gives the same deviates, another seed others."""
    if model == "turbulence":
        one, again, two = (turbulence_record(Disturbance(turbulence="dryden", seed=s), 0.01, 500) for s in (1, 1, 2))
        assert np.array_equal(one, again) and not np.allclose(one, two)
        return
    from vtolftc import simulate

    sets = ["sensors.model='noisy'", "sensors.rate_std=[0.1,0.1,0.1]", "sim.t_final=0.2"]
    runs = [simulate(load_scenario("practical-a", [*sets, f"sensors.seed={s}"])) for s in (1, 1, 2)]
    assert np.array_equal(runs[0]["tau_n"], runs[1]["tau_n"]) and not np.allclose(runs[0]["tau_n"], runs[2]["tau_n"])
