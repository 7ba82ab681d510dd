"""The controller's model of the vehicle (controller.model_mass, controller.model_inertia): the law
uses it, the plant keeps vehicle.*; empty keys change nothing, to the last bit."""

import numpy as np
import pytest

from vtolftc import ConfigError, Controller, load_scenario, simulate
from vtolftc.cli import main
from vtolftc.sim import records as L

SHORT = ["sim.t_final=32"]


def test_the_plants_own_values_as_the_model_change_nothing_bit_for_bit():
    plain = simulate(load_scenario("practical-b", SHORT))
    same = simulate(load_scenario("practical-b", [*SHORT, "controller.model_mass=0.85",
                                                  "controller.model_inertia=[4.856e-3, 4.856e-3, 8.801e-3]"]))  # fmt: skip
    assert np.array_equal(plain.log, same.log)


def test_the_law_uses_its_model_and_the_plant_its_own_mass():
    scn = load_scenario("practical-b", ["controller.model_mass=1.1", "controller.model_inertia=[6e-3, 6e-3, 1e-2]"])
    ctrl = Controller.from_scenario(scn, "rftc")
    cmd = ctrl.step(0.0, ctrl.initial_state())
    u_c = cmd.diagnostics[L.CO_UC : L.CO_UC + 3]
    assert cmd.thrust == pytest.approx(1.1 * np.linalg.norm(u_c), rel=1e-14)  # (20) with the model's m
    # the plant: the first logged acceleration is the thrust over the plant's 0.85 kg
    r = simulate(load_scenario("practical-b", ["controller.model_mass=1.1", "sim.t_final=0.002",
                                               "sim.log_dt=0.001", "disturbance.kind='none'"]))  # fmt: skip
    a_z = (r["v"][1, 2] - r["v"][0, 2]) / 1e-3
    t_n = r["T_n"][0]
    assert a_z == pytest.approx(t_n / 0.85 - 9.81, rel=2e-2)
    assert abs(a_z - (t_n / 1.1 - 9.81)) > 1.0


def test_a_mass_error_is_carried_by_the_fault_tolerant_terms_and_not_by_the_baseline():
    """20 % light in the law's model: the robust terms absorb it; the baseline sags."""
    sets = ["sim.t_final=50", "controller.model_mass=0.68"]  # after-fault window: from 40 s
    rftc = simulate(load_scenario("practical-b", sets), "rftc").metrics()
    base = simulate(load_scenario("practical-b", sets), "baseline").metrics()
    assert rftc["status"] == "completed" and rftc["pos_err_rms_settled"] < 0.05
    assert base["pos_err_rms_settled"] > 10 * rftc["pos_err_rms_settled"]


def test_check_names_the_mismatch_and_bad_models_are_refused(capsys):
    assert main(["check", "practical-b", "--set", "controller.model_mass=1.02"]) == 3  # (24) and (25) fail
    out = capsys.readouterr().out
    assert "model mismatch" in out and "(+20.0 %)" in out
    with pytest.raises(ConfigError, match="controller.model_inertia"):
        load_scenario("practical-b", ["controller.model_inertia=[1e-3, -1e-3, 1e-3]"])
    with pytest.raises(ConfigError, match="controller.model_mass"):
        load_scenario("practical-b", ["controller.model_mass=-1"])
