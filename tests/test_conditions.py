"""Each of the paper's conditions on its own (``studies.conditions``), against hand-computed values."""

import json
import math

import numpy as np
import pytest

from vtolftc import load_scenario
from vtolftc.studies import conditions as cond

COMPILED_LOOP = False  # no simulation loop (the step API, compiled here if need be): run while another worker compiles the loop (conftest)

HOVER = ["reference.kind='hover'", "reference.position=[0,0,5]", "initial.position=[0,0,5]", "sim.t_final=10"]


def _one(conds, name):
    (c,) = [c for c in conds if c.name == name]
    return c


def test_model_mismatch_is_a_note_only_when_the_law_believes_another_vehicle():
    assert cond.model_mismatch(load_scenario("paper-a")) == []
    (c,) = cond.model_mismatch(load_scenario("paper-a", ["controller.model_mass=1.02"]))  # paper: 0.85 kg
    assert c.holds is None and "+20.0 %" in c.numbers


@pytest.mark.parametrize("eps, eps_bar, holds", [(0.3, 0.35, True), (0.4, 0.35, False), (0.349, 0.35, True)])
def test_assumption_1_compares_the_sup_of_the_loss_after_onset_with_its_bound(eps, eps_bar, holds):
    scn = load_scenario("paper-a", [*HOVER, "faults.onset=2", f"faults.eps={eps}", f"controller.eps_bar={eps_bar}"])
    (c,) = cond.assumption_1(scn, cond.Signals.of(scn))
    assert c.holds is holds and f"sup eps = {eps:.4g}" in c.numbers


def test_assumption_1_reads_the_loss_only_after_the_onset():
    """A loss that is only an expression before the onset (clock absolute, onset 5 s) is not counted."""
    scn = load_scenario("paper-a", [*HOVER, "faults.onset=5", "faults.eps='0.05*t'", "controller.eps_bar=0.55"])
    (c,) = cond.assumption_1(scn, cond.Signals.of(scn))
    assert "sup eps = 0.5 " in c.numbers + " " and c.holds  # 0.05 t reaches 0.5 at t_final = 10 s


def test_assumption_2_bounds_the_thrust_bias_and_force_over_the_mass():
    """rho_p's bound is (sup|T_d| + sup|d_f,i|) / m: T_d = 0.85 N, d_f = [1.7, 0, 0] N on 0.85 kg
    gives [3, 1, 1] m/s^2; rho_a adds the torque bias and disturbance torque."""
    scn = load_scenario(
        "paper-a",
        [*HOVER, "faults.onset=0", "faults.T_d=0.85", "disturbance.kind='constant'", "disturbance.force=[1.7,0,0]",
         "disturbance.torque=[0,0.2,0]", "faults.tau_d=[0,0.1,0]", "controller.rho_p=[3,1,1]",
         "controller.rho_a=[0.1,0.29,0.1]"],
    )  # fmt: skip
    rho_p, rho_a = cond.assumption_2(scn, cond.Signals.of(scn))
    assert rho_p.holds and "[3, 1, 1]" in rho_p.numbers
    assert not rho_a.holds and "[0, 0.3, 0]" in rho_a.numbers  # 0.3 > 0.29


def test_proposition_2_against_the_formulas_of_24_and_25():
    """Hover (no reference acceleration): (24) is (1 + varsigma)|bar rho_p| < g and (25)'s bound is
    (g - (1 + varsigma)|bar rho_p|) / (2 + 2 sqrt(2) varsigma), varsigma = eps/sqrt(2 eps^2 - 2 sqrt(3) eps + 1)."""
    scn = load_scenario("paper-a", [*HOVER, "controller.eps_bar=0.3", "controller.rho_p=[1,2,2]", "controller.k_p=2"])
    first, second, gain = cond.proposition_2(scn)
    vs = 0.3 / math.sqrt(2 * 0.09 - 2 * math.sqrt(3) * 0.3 + 1)
    assert cond.varsigma(0.3) == pytest.approx(vs, rel=1e-14)
    assert first.holds  # 0.3 < (sqrt(3) - 1) / 2 = 0.366
    assert second.holds and f"{(1 + vs) * 3.0:.4g} < g" in second.numbers
    rhs = (9.81 - (1 + vs) * 3.0) / (2 + 2 * math.sqrt(2) * vs)
    assert gain.holds is (2.0 < rhs) and f"{'<' if gain.holds else '>='} the bound {rhs:.4g}" in gain.numbers
    too_big = load_scenario(
        "paper-a", [*HOVER, "controller.eps_bar=0.3", "controller.rho_p=[1,2,2]", "controller.k_p=5"]
    )
    assert not cond.proposition_2(too_big)[2].holds  # 5 > rhs = 2.7


def test_proposition_2_without_varsigma_fails_both_parts():
    """Past 2 eps^2 - 2 sqrt(3) eps + 1 = 0 (eps = 0.366 ... 1.37) varsigma does not exist."""
    scn = load_scenario("paper-a", [*HOVER, "controller.eps_bar=0.5"])
    first, second, gain = cond.proposition_2(scn)
    assert not first.holds and not second.holds and not gain.holds
    assert math.isnan(cond.varsigma(0.5)) and "undefined" in gain.numbers


def test_the_initial_pitch_interval_of_29():
    assert cond.initial_pitch_bounds(0.0) == (-math.pi / 2, math.pi / 2)
    assert cond.initial_pitch_bounds(0.2) == pytest.approx((-math.pi / 2 + 0.4, math.pi / 2))
    assert cond.initial_pitch_bounds(-0.3) == pytest.approx((-math.pi / 2, math.pi / 2 - 0.6))
    (c,) = cond.initial_pitch(load_scenario("paper-a"))
    lo, hi = cond.initial_pitch_bounds(float(c.numbers.split("theta_c(0) = ")[1].split()[0]))
    assert c.holds is (lo < load_scenario("paper-a").initial.euler[1] < hi)


def test_the_attitude_period_condition_fails_past_the_limit():
    """paper-a's own 1e-5 s period is inside the limit; 1e-3 s is far outside it."""
    (ok,) = cond.attitude_period(load_scenario("paper-a"))
    (bad,) = cond.attitude_period(load_scenario("paper-a", ["sim.dt=1e-3", "sim.control_dt=1e-3"]))
    assert ok.holds and not bad.holds


def test_evaluate_is_the_conditions_in_the_paper_order():
    scn = load_scenario("quad-rotor-fault")
    names = [c.name for c in cond.evaluate(scn)]
    assert names == [
        "Assumption 1 (16)", "rotor faults at the wrench level", "Assumption 2 (17), rho_p", "Assumption 2 (17), rho_a",
        "(24) first part", "(24) second part", "(25) gain bound", "(29) initial pitch", "attitude loop control period",
    ]  # fmt: skip
    assert np.all([isinstance(c.numbers, str) and c.meaning for c in cond.evaluate(scn)])


def test_rotor_faults_enter_assumptions_1_and_2_at_the_wrench_level_by_hand():
    """Rotor 1 of an x frame loses 40 % and gains a 0.1 N bias: at hover every rotor gives f_h = m g / 4,
    so eps_w = 0.4 f_h / (m g) = 0.1, T_d,w = 0.1 N, and the lost thrust -0.4 f_h + 0.1 N of rotor 1
    (at (+d, -d) with d = arm / sqrt 2, spinning so that +C) is a torque [d, -d, C] times it."""
    sets = [*HOVER, "actuators.model='rotors'", "vehicle.layout='x'", "faults.onset=1", "faults.eps=0",
            "faults.rotor_eps=[0.4,0,0,0]", "faults.rotor_bias=[0.1,0,0,0]", "faults.eps_tau=[0,0,0]", "faults.T_d=0",
            "faults.tau_d=[0,0,0]", "disturbance.kind='none'"]  # fmt: skip
    scn = load_scenario("paper-a", sets)
    sig = cond.Signals.of(scn)
    v = scn.vehicle
    f_h = v.mass * v.gravity / 4
    lost = -0.4 * f_h + 0.1
    d = v.arm / math.sqrt(2)
    a1 = _one(cond.assumption_1(scn, sig), "Assumption 1 (16)")
    assert a1.values["sup_eps"] == pytest.approx(0.1, rel=1e-12)
    note = _one(cond.rotor_faults(scn, sig), "rotor faults at the wrench level")
    np.testing.assert_allclose(note.values["sup_torque_w"], np.abs([d * lost, -d * lost, v.anti_torque * lost]), rtol=1e-12)
    a2 = cond.assumption_2(scn, sig)
    rho_a = _one(a2, "Assumption 2 (17), rho_a").values["sup_rho_a"]
    np.testing.assert_allclose(rho_a, note.values["sup_torque_w"], rtol=1e-12)  # no other torque fault or disturbance
    assert _one(a2, "Assumption 2 (17), rho_p").values["sup_rho_p_bound"][2] == pytest.approx(0.1 / v.mass, rel=1e-12)
    lost_scn = load_scenario("paper-a", [*sets, "faults.rotor_eps=[0,0,0,0]", "faults.rotor_bias=[0,0,0,0]",
                                          "faults.rotor_mode=['lost','ok','ok','ok']"])
    a1 = _one(cond.assumption_1(lost_scn, cond.Signals.of(lost_scn)), "Assumption 1 (16)")
    assert a1.values["sup_eps"] == pytest.approx(0.25, rel=1e-12)  # a lost rotor: a quarter of the hover thrust
    assert a1.holds is (0.25 < lost_scn.controller.eps_bar)


def test_a_failing_sufficient_condition_says_it_is_sufficient_not_necessary(capsys):
    from vtolftc.cli import main

    assert main(["check", "quad-rotor-fault"]) == 3  # (25) fails, yet the preset flies and recovers
    out = capsys.readouterr().out
    block = out[out.index("(25) gain bound") :].split("(29)")[0]
    assert "sufficient, not necessary" in block
    assert "sufficient, not necessary" not in out[out.index("attitude loop control period") :]
    assert main(["check", "quad-rotor-fault", "--controller", "se3"]) == 0
    assert "the paper's law, rftc" in capsys.readouterr().out
    assert main(["check", "quad-rotor-fault", "--controller", "baseline", "--json"]) == 3
    doc = json.loads(capsys.readouterr().out)
    assert doc["controller"] == "baseline"
    assert _dict(doc, "Assumption 2 (17), rho_a")["values"]["bar_rho_a"] == [0.0, 0.0, 0.0]  # the variant's keys


def _dict(doc, name):
    (c,) = [c for c in doc["conditions"] if c["name"] == name]
    return c
