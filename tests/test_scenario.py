"""The scenario schema and its loading on their own (``scenario.schema``, ``sections``, ``config``)."""

import math

import numpy as np
import pytest

from vtolftc import ConfigError, load_scenario
from vtolftc.base.schema import Spec
from vtolftc.errors import ScenarioNotFound
from vtolftc.scenario import config
from vtolftc.scenario.sections import ControllerSection, Sim, Vehicle


@pytest.mark.parametrize(
    "spec, value, ok",
    [
        (Spec("float", lo=0.0), 0.0, False),  # open bound: 0 is refused
        (Spec("float", lo=0.0, lo_open=False), 0.0, True),  # closed bound: 0 is allowed
        (Spec("float", hi=1.0), 1.0, False),
        (Spec("float", hi=1.0, hi_open=False), 1.0, True),
        (Spec("float"), True, False),  # a bool is not a number
        (Spec("float"), "1.0", False),
        (Spec("vec3", lo=0.0), [1, 2, 3], True),
        (Spec("vec3", lo=0.0), [1, -2, 3], False),
        (Spec("vec3"), [1, 2], False),
        (Spec("choice", choices=("a", "b")), "b", True),
        (Spec("choice", choices=("a", "b")), "c", False),
        (Spec("rotor_choices", choices=("ok", "lost")), ["ok", "ok", "lost", "ok"], True),
        (Spec("rotor_choices", choices=("ok", "lost")), ["ok", "ok", "lost", "ok", "ok", "ok"], True),
        (Spec("rotor_choices", choices=("ok", "lost")), ["ok", "ok", "gone", "ok"], False),
        (Spec("rotor_choices", choices=("ok", "lost")), ["ok"] * 9, False),  # more than MAX_ROTORS
        (Spec("inertia"), [1e-3, 1e-3, 2e-3], True),
        (Spec("inertia"), [[1e-3, 1e-4, 0], [0, 1e-3, 0], [0, 0, 2e-3]], False),  # not symmetric
        (Spec("inertia"), [[1e-3, 2e-3, 0], [2e-3, 1e-3, 0], [0, 0, 2e-3]], False),  # not positive definite
        (Spec("signal"), "0.2 + 0.1*sin(3*t)", True),
        (Spec("signal"), "0.2 + t**2", False),  # not one of the supported terms
        (Spec("text"), "a name", True),
    ],
)
def test_a_key_reads_what_its_spec_allows_and_names_itself_when_it_refuses(spec, value, ok):
    if ok:
        spec.read("sec.key", value)
    else:
        with pytest.raises(ConfigError) as e:
            spec.read("sec.key", value)
        assert "sec.key" in str(e.value)


def test_a_section_record_validates_on_construction_and_normalises_lists():
    with pytest.raises(ConfigError, match="vehicle.mass"):
        Vehicle(mass=-1.0)
    v = Vehicle(mass=1.2, inertia=[0.01, 0.01, 0.02])
    assert v.mass == 1.2 and v.inertia == ((0.01, 0.0, 0.0), (0.0, 0.01, 0.0), (0.0, 0.0, 0.02))
    assert np.array_equal(v.J, np.diag([0.01, 0.01, 0.02]))
    assert Sim(t_final=5.0).t_final == 5.0


def test_the_controller_section_holds_every_registered_laws_keys():
    from dataclasses import fields

    from vtolftc.control.registry import LAWS

    names = {f.name for f in fields(ControllerSection)}
    for law in LAWS:
        assert set(law.keys) <= names, law.name
    assert {"model_mass", "model_inertia", "model_inertia_scale", "sizing"} <= names
    assert config.Controller is ControllerSection  # the name it had before


def test_from_dict_refuses_an_unknown_key_and_suggests_the_nearest():
    with pytest.raises(ConfigError) as e:
        config.from_dict({"vehicle": {"mas": 1.0}})
    assert "vehicle.mas" in str(e.value) and "vehicle.mass" in str(e.value)
    with pytest.raises(ConfigError, match="a table"):
        config.from_dict({"vehicle": 3})


def test_overrides_are_toml_values_and_every_one_is_checked():
    assert config.parse_override("faults.onset=20") == ("faults.onset", 20)
    assert config.parse_override("initial.position=[1, 2, 3]") == ("initial.position", [1, 2, 3])
    assert config.parse_override("faults.eps=0.2*t") == ("faults.eps", "0.2*t")  # not TOML: a string
    with pytest.raises(ConfigError, match="a finite number"):
        config.parse_override("faults.onset=inf")
    with pytest.raises(ConfigError, match="dotted.key=value"):
        config.parse_override("faults.onset")
    raw = config.apply_overrides({"faults": {"onset": 1.0}}, ["faults.onset=2", "sim.dt=1e-3"])
    assert raw == {"faults": {"onset": 2}, "sim": {"dt": 1e-3}}
    with pytest.raises(ConfigError, match="sim.dtt"):
        config.apply_overrides({}, ["sim.dt=1e-3", "sim.dtt=1"])


def test_a_file_starts_from_its_base_and_overrides_key_by_key(tmp_path):
    parent = tmp_path / "parent.toml"
    parent.write_text('base = "paper-a"\n[faults]\nonset = 12.0\n[sim]\nt_final = 20.0\n')
    child = tmp_path / "child.toml"
    child.write_text('base = "parent.toml"\nname = "child"\n[sim]\nt_final = 15.0\n')
    scn = load_scenario(child)
    paper = load_scenario("paper-a")
    assert scn.name == "child" and scn.sim.t_final == 15.0 and scn.faults.onset == 12.0
    assert scn.controller == paper.controller and scn.vehicle == paper.vehicle


def test_a_file_without_its_own_name_is_named_after_its_file_not_its_base(tmp_path):
    # it was named (and so foldered: runs/<name>_<controller>) as its base, and a run of the base
    # replaced the user's run in that folder
    y6 = tmp_path / "y6.toml"
    y6.write_text('base = "hexa-fault"\n[vehicle]\nspin = "PNPNPN"\n[sim]\nt_final = 3.0\n')
    scn = load_scenario(y6)
    base = load_scenario("hexa-fault")
    assert scn.name == "y6"
    assert scn.description == f"{base.description} (y6 starts from hexa-fault and sets vehicle.spin, sim.t_final)"
    bare = tmp_path / "bare.toml"
    bare.write_text('base = "y6.toml"\n')
    assert load_scenario(bare).name == "bare"
    assert load_scenario(bare).description == f"{scn.description} (bare starts from y6.toml)"
    named = tmp_path / "named.toml"
    named.write_text('base = "y6.toml"\nname = "mine"\ndescription = "my words"\n')
    assert (load_scenario(named).name, load_scenario(named).description) == ("mine", "my words")
    # a file name a name may not be (too long, a control character) gives a name that may be, not an error
    # about a name the user never wrote
    for stem, name in (("a" * 230, "a" * config.NAME_MAX), ("tab\there", "tabhere")):
        (tmp_path / f"{stem}.toml").write_text('base = "y6.toml"\n')
        assert load_scenario(tmp_path / f"{stem}.toml").name == name


def test_a_cycle_of_bases_and_a_missing_file_are_one_line_errors(tmp_path):
    a, b = tmp_path / "a.toml", tmp_path / "b.toml"
    a.write_text('base = "b.toml"\n')
    b.write_text('base = "a.toml"\n')
    with pytest.raises(ConfigError, match="base"):
        load_scenario(a)
    with pytest.raises(ScenarioNotFound, match="nope"):
        load_scenario(tmp_path / "nope.toml")


def test_to_toml_reads_back_to_the_same_scenario(tmp_path):
    for name in ("paper-a", "quad-rotor-fault", "airframe-fault", "practical-a-noisy"):
        scn = load_scenario(name)
        path = tmp_path / f"{name}.toml"
        path.write_text(config.to_toml(scn))
        back = load_scenario(path)
        assert back.to_dict() | {"name": name} == scn.to_dict(), name


def test_validation_checks_the_time_grid_across_keys():
    with pytest.raises(ConfigError, match="sim.control_dt"):
        load_scenario("paper-a", ["sim.dt=1e-4", "sim.control_dt=1.5e-4"])
    with pytest.raises(ConfigError, match="sim.t_final"):
        load_scenario("paper-a", ["sim.dt=1e-3", "sim.control_dt=1e-3", "sim.log_dt=1e-2", "sim.t_final=1.0005"])
    assert config.log_rows(Sim(t_final=1.0, dt=1e-3, control_dt=1e-3, log_dt=1e-2)) == 102  # 100 + first + last
    assert math.isclose(config.MAX_STEPS, 5e8)
