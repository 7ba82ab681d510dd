"""What breaks trust cannot happen: no command removes another command's outputs, a run folder flies
again what it was, a Python controller's parameters travel as literals, every metric is defined for
the law that flew or None, a saved run draws its figures again."""

import json
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from vtolftc import Controller, load_scenario, simulate
from vtolftc.base.outputs import LOCK_NAME, MANIFEST_NAME, OutputFolder, write_text, writer
from vtolftc.cli import EXIT_OK, EXIT_USAGE, main
from vtolftc.control.registry import CONTROLLERS
from vtolftc.errors import ConfigError, ScenarioWarning
from vtolftc.sim.metric_defs import LAW_METRICS, NOT_DEFINED
from vtolftc.sim.result import SimulationResult
from vtolftc.sim.run import control_at

COMPILED_BATCH = True  # flies the batch engine (conftest._compiled_once)

FAST = ["--set", "sim.t_final=0.3", "--set", "faults.onset=0.1", "--set", "faults.rotor_onset=[0.1,0.1,0.1,0.1]",
        "--no-plots"]  # fmt: skip
TIMING = {"wall_time_s", "compile_time_s", "steps_per_s"}


def _files(d: Path) -> dict[str, bytes]:
    """Every file below ``d`` and its bytes (the lock file, which any writer may take, left out)."""
    return {p.relative_to(d).as_posix(): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file() and p.name != LOCK_NAME}


def _cmp_args(d):
    return ["compare", "quad-rotor-fault", "--controllers", "rftc,se3", "--out", str(d), *FAST]


# ---- 1. nothing lost --------------------------------------------------------------------------

WRITERS = {
    "run": lambda d: main(["run", "quad-rotor-fault", "--out", str(d), *FAST]),
    "run_other_controller": lambda d: main(["run", "quad-rotor-fault", "--controller", "se3", "--out", str(d), *FAST]),
    "run_other_scenario": lambda d: main(["run", "airframe-fault", "--out", str(d), *FAST]),
    "compare": lambda d: main(_cmp_args(d)),
}


def _reproduce_folder(d: Path) -> int:  # what reproduce leaves: its identity, a report and run folders
    with OutputFolder(d, identity=writer("reproduce")):
        write_text(d / "REPORT.md", "# report\n")
        (d / "paper-a_rftc").mkdir()
        write_text(d / "paper-a_rftc" / "metrics.json", "{}\n")
    return EXIT_OK


def _campaign_folder(d: Path) -> int:  # what a campaign leaves: campaign.json and its chunks
    (d / "chunks").mkdir(parents=True)
    (d / "campaign.json").write_text(json.dumps({"name": "tiny", "digest": "abc"}))
    (d / "chunks" / "chunk-00000.parquet").write_bytes(b"rows")
    return EXIT_OK


WRITERS["reproduce"] = _reproduce_folder
WRITERS["campaign"] = _campaign_folder

COMMANDS = {  # each refuses at once, before it flies anything
    "run": lambda d, *x: main(["run", "quad-rotor-fault", "--out", str(d), *FAST, *x]),
    "compare": lambda d, *x: main([*_cmp_args(d), *x]),
    "reproduce": lambda d, *x: main(["reproduce", "--out", str(d), *x]),
    "campaign": lambda d, *x: main(["campaign", "loe-map", "--out", str(d), "--no-report", *x]),
}
# every pair but a command and its own outputs (a rerun replaces them; a campaign resumes its own)
PAIRS = [(w, c) for w in WRITERS for c in COMMANDS if w != c]


@pytest.mark.parametrize("written_by, command", PAIRS)
def test_no_command_cleans_a_folder_that_holds_another_commands_outputs(written_by, command, tmp_path, capsys):
    d = tmp_path / "out"
    assert WRITERS[written_by](d) == EXIT_OK
    before = _files(d)
    capsys.readouterr()
    assert COMMANDS[command](d) == EXIT_USAGE
    err = [ln for ln in capsys.readouterr().err.splitlines() if not ln.startswith("vtolftc: warning:")]
    assert len(err) == 1 and "Traceback" not in err[0]
    said = {"run": "vtolftc run", "run_other_controller": "--controller se3", "run_other_scenario": "airframe-fault",
            "compare": "vtolftc compare", "reproduce": "vtolftc reproduce", "campaign": "campaign 'tiny'"}[written_by]  # fmt: skip
    assert said in err[0], err[0]
    if command != "campaign" and written_by != "campaign":
        assert "--overwrite" in err[0]
    assert _files(d) == before  # nothing removed, nothing added


def test_a_rerun_replaces_its_own_outputs_and_overwrite_replaces_another_commands(tmp_path, capsys):
    d = tmp_path / "out"
    assert main(_cmp_args(d)) == EXIT_OK
    assert (d / "COMPARE.md").is_file() and (d / "se3" / "metrics.json").is_file()
    assert not list(d.glob("*.png")) and "No figures: compare --no-plots" in (d / "COMPARE.md").read_text()
    assert main(_cmp_args(d)) == EXIT_OK  # the same command again: its own outputs, replaced
    assert main(["run", "quad-rotor-fault", "--out", str(d), *FAST]) == EXIT_USAGE
    assert main(["run", "quad-rotor-fault", "--out", str(d), *FAST, "--overwrite"]) == EXIT_OK
    assert not (d / "COMPARE.md").exists() and not (d / "se3").exists() and (d / "metrics.json").is_file()
    (d / "notes.txt").write_text("a user's own file")  # never removed, even told to overwrite
    assert main(["run", "quad-rotor-fault", "--controller", "se3", "--out", str(d), *FAST, "--overwrite"]) == EXIT_USAGE
    assert "notes.txt" in capsys.readouterr().err and (d / "notes.txt").is_file()


def test_a_parent_of_run_folders_is_not_a_folder_to_clean(tmp_path, capsys):
    runs = tmp_path / "runs"
    assert main(["run", "quad-rotor-fault", "--out", str(runs / "a"), *FAST]) == EXIT_OK
    assert main(["run", "quad-rotor-fault", "--out", str(runs), *FAST]) == EXIT_USAGE
    assert "in 'a'" in capsys.readouterr().err and (runs / "a" / "metrics.json").is_file()
    # a run folder made inside another run's folder is not the outer run's to remove when it reruns
    assert main(["run", "airframe-fault", "--out", str(runs / "a" / "inner"), *FAST]) == EXIT_OK
    assert main(["run", "quad-rotor-fault", "--out", str(runs / "a"), *FAST]) == EXIT_USAGE
    assert "airframe-fault" in capsys.readouterr().err and (runs / "a" / "inner" / "metrics.json").is_file()


def test_report_keeps_the_folders_identity_so_the_same_command_still_replaces_it(tmp_path):
    d = tmp_path / "out"
    assert main(_cmp_args(d)) == EXIT_OK
    assert main(["report", str(d / "rftc")]) == EXIT_OK  # adds REPORT.md (and a manifest) to a run of the compare
    assert main(_cmp_args(d)) == EXIT_OK
    assert json.loads((d / MANIFEST_NAME).read_text())["writer"]["command"] == "compare"
    assert main(["run", "quad-rotor-fault", "--out", str(d / "rftc"), *FAST]) == EXIT_USAGE  # the compare's run, not its


# ---- 2. and 3. a folder flies again what it was ------------------------------------------------


def _metrics(d: Path) -> dict:
    m = json.loads((d / "metrics.json").read_text())
    return {k: v for k, v in m.items() if k not in TIMING and k != "about"}


def _series(d: Path) -> dict:
    with np.load(d / "timeseries.npz") as z:
        return {k: z[k].copy() for k in z.files}


@pytest.mark.parametrize("controller", list(CONTROLLERS))
def test_a_run_folder_reruns_its_controller_bit_for_bit(controller, tmp_path, capsys):
    a, b, c = tmp_path / "a", tmp_path / "b", tmp_path / "c"
    assert main(["run", "quad-rotor-fault", "--controller", controller, "--out", str(a), *FAST]) == EXIT_OK
    assert load_scenario(a).controller.name == controller
    assert main(["run", str(a / "scenario.toml"), "--out", str(b), "--no-plots"]) == EXIT_OK
    assert main(["run", str(a), "--out", str(c), "--no-plots"]) == EXIT_OK
    assert _metrics(a)["controller"] == controller
    for d in (b, c):
        assert _metrics(d) == _metrics(a)
        sa, sd = _series(a), _series(d)
        assert all(np.array_equal(sa[k], sd[k], equal_nan=True) for k in sa)


MODULE = '''
import numpy as np
from vtolftc import Command


class Gain:
    """A PD hover law whose gains are arguments."""

    def __init__(self, scenario, k_p=[2.0, 2.0, 3.0], k_d=2.5, k_att=40.0):
        v = scenario.vehicle
        self.m, self.g, self.J = v.mass, v.gravity, np.diag(v.J)
        self.k_p, self.k_d, self.k_att = np.asarray(k_p, float), k_d, k_att

    def step(self, t, s, sp):
        e = np.asarray(s.position) - sp.position
        f = self.m * (self.g - self.k_p[2] * e[2] - self.k_d * (s.velocity[2] - sp.velocity[2]))
        return Command.wrench(f, -self.k_att * self.J * np.asarray(s.omega))
'''


def test_a_python_controller_with_literal_arguments_is_recorded_and_reruns(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "trustlaws_a.py").write_text(MODULE)
    text = "trustlaws_a:Gain(k_p=[4, 4, 6], k_att=30.0)"
    assert main(["run", "quad-rotor-fault", "--controller", text, "--out", "a", *FAST]) == EXIT_OK
    assert load_scenario(tmp_path / "a").controller.name == text  # the canonical text, recorded
    other = ["run", "quad-rotor-fault", "--controller", "trustlaws_a:Gain(k_p=[1, 1, 1], k_att=30.0)", "--out", "o", *FAST]
    assert main(other) == EXIT_OK
    assert main(["run", "a", "--out", "b", "--no-plots"]) == EXIT_OK
    assert _metrics(tmp_path / "b") == _metrics(tmp_path / "a") != _metrics(tmp_path / "o")  # the arguments flew
    for bad, words in (("trustlaws_a:Gain(katt=300)", "did you mean 'k_att'?"),
                       ("trustlaws_a:Gain(k=open('x'))", "Python literals"),
                       ("trustlaws_a:Gain(1, 2, 3, 4)", "arguments Gain(scenario, ...) accepts"),
                       ("trustlaws_a:Gain(k_p=[1,", "module:factory")):  # fmt: skip
        capsys.readouterr()
        assert main(["run", "quad-rotor-fault", "--controller", bad, "--out", "x", *FAST]) == EXIT_USAGE
        err = [ln for ln in capsys.readouterr().err.splitlines() if not ln.startswith("vtolftc: warning:")]
        assert len(err) == 1 and words in err[0] and "Traceback" not in err[0], err
    (tmp_path / "trustlaws_a.py").unlink()  # gone at rerun: one line naming the import path
    monkeypatch.delitem(sys.modules, "trustlaws_a")  # imported by the runs above, in this process
    capsys.readouterr()
    assert main(["run", "a", "--out", "c", "--no-plots"]) == EXIT_USAGE
    err = [ln for ln in capsys.readouterr().err.splitlines() if not ln.startswith("vtolftc: warning:")]
    assert len(err) == 1 and "trustlaws_a:Gain" in err[0] and "importing 'trustlaws_a'" in err[0]
    assert not (tmp_path / "c").exists()


def test_compare_flies_python_controllers_with_commas_in_their_arguments(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "trustlaws_d.py").write_text(MODULE)
    names = "se3,trustlaws_d:Gain(k_p=[4, 4, 6])"
    assert main(["compare", "quad-rotor-fault", "--controllers", names, "--out", "cmp", *FAST]) == EXIT_OK
    flown = load_scenario(tmp_path / "cmp" / "trustlaws_d_Gain_k_p_4_4_6").controller.name
    assert flown == "trustlaws_d:Gain(k_p=[4, 4, 6])"


def test_an_object_handed_to_simulate_is_recorded_as_such_and_does_not_fly_again_by_itself(tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(tmp_path))
    (tmp_path / "trustlaws_b.py").write_text(MODULE)
    import trustlaws_b

    scn = load_scenario("quad-rotor-fault", ["sim.t_final=0.2"])
    r = simulate(scn, trustlaws_b.Gain(scn))
    assert r.scenario.controller.name == "<python Gain>"
    r.save(tmp_path / "api")
    with pytest.raises(ConfigError, match="controller_spec"):
        simulate(tmp_path / "api")
    r2 = simulate(scn, trustlaws_b.Gain(scn), controller_spec="trustlaws_b:Gain")
    r2.save(tmp_path / "api2")
    again = simulate(tmp_path / "api2")  # flies the recorded text
    assert np.array_equal(again.log, r2.log)


def test_control_at_steps_the_controller_it_is_given():
    scn = load_scenario("quad-rotor-fault")
    x = np.array([0.3, -0.2, 4.8, 0, 0, 0, 1, 0, 0, 0, 0.1, 0, 0])
    for name in ("se3", "pid", "rftc"):
        expect = Controller(scn, name).step(0.0, x).diagnostics
        assert np.array_equal(control_at(scn, 0.0, x, controller=name), expect)
    assert not np.array_equal(control_at(scn, 0.0, x, "se3"), control_at(scn, 0.0, x, "rftc"))


# ---- 4. every metric defined for the law that flew -------------------------------------------


def test_law_internal_metrics_are_none_for_the_laws_that_do_not_define_them(tmp_path, monkeypatch):
    from vtolftc.control.registry import LAWS

    for law in LAWS:
        assert set(law.metrics) <= set(LAW_METRICS), law.name
    scn = load_scenario("quad-rotor-fault", ["sim.t_final=0.5"])
    for name in CONTROLLERS:
        r = simulate(scn, name)
        m, about = r.metrics(), r.metrics_about()
        defined = next(law for law in LAWS if law.name == CONTROLLERS[name].law).metrics
        for k in LAW_METRICS:
            if k in defined:
                assert not about[k]["meaning"].startswith(NOT_DEFINED)
            else:
                assert m[k] is None and about[k]["meaning"].startswith(NOT_DEFINED), (name, k)
    assert simulate(scn, "rftc").metrics()["u_cz_min"] > 0  # the paper's law: u_c,z of (23), defined
    monkeypatch.syspath_prepend(str(tmp_path))
    (tmp_path / "trustlaws_c.py").write_text(MODULE)
    import trustlaws_c

    m = simulate(scn, trustlaws_c.Gain(scn)).metrics()
    assert all(m[k] is None for k in LAW_METRICS)  # a Python controller has no u_c, no barrier


def test_the_after_fault_twin_of_unallocated_leaves_out_the_start_up():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ScenarioWarning)
        scn = load_scenario("quad-rotor-fault", ["sim.t_final=4", "faults.onset=2", "faults.rotor_onset=[2,2,2,2]",
                                                 "sim.log_dt=1e-3"])  # fmt: skip
    r = simulate(scn, "rftc")  # its start-up saturates the rotors
    m = r.metrics()
    un = np.abs(r["unallocated"])
    after = r.time >= 2.0 - 1e-12
    assert m["unallocated_max_abs"] == pytest.approx(un.max(axis=0).tolist(), rel=0, abs=0)  # log = control period
    assert m["unallocated_max_abs_after_fault"] == pytest.approx(un[after].max(axis=0).tolist(), rel=0, abs=0)
    assert max(m["unallocated_max_abs"]) > max(m["unallocated_max_abs_after_fault"])  # the start-up's is larger


def test_a_fault_of_size_zero_reports_no_onset():
    scn = load_scenario("quad-rotor-fault", ["sim.t_final=0.5", "faults.rotor_eps=[0,0,0,0]", "faults.rotor_bias=[0,0,0,0]"])
    assert simulate(scn, "se3").metrics()["fault_onset"] is None
    scn = load_scenario("quad-rotor-fault", ["sim.t_final=0.5", "faults.onset=0.1", "faults.rotor_onset=[0.1,0.1,0.1,0.1]"])
    assert simulate(scn, "se3").metrics()["fault_onset"] == pytest.approx(0.1)


# ---- 5. a saved run draws its figures ------------------------------------------------------------


def test_plot_draws_a_saved_runs_figures_from_its_folder(tmp_path, capsys):
    d = tmp_path / "r"
    assert main(["run", "quad-rotor-fault", "--controller", "se3", "--out", str(d), *FAST]) == EXIT_OK
    assert not list(d.glob("*.png"))
    loaded = SimulationResult.load(d)
    flown = simulate(load_scenario(d))
    assert np.array_equal(loaded.log, flown.log) and np.array_equal(loaded.stats, flown.stats, equal_nan=True)
    assert {k: v for k, v in loaded.metrics().items() if k not in TIMING} == _metrics(d)
    assert main(["plot", str(d)]) == EXIT_OK
    assert (d / "fig_position_error.png").is_file() and (d / "fig_rotors.png").is_file()
    assert "fig_rotors.png" in json.loads((d / MANIFEST_NAME).read_text())["files"]
    assert main(["plot", str(tmp_path)]) == EXIT_USAGE
    assert "not a run folder" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    import vtolftc

    assert exc.value.code == 0 and capsys.readouterr().out.strip() == f"vtolftc {vtolftc.__version__}"  # pyproject's too


# ---- 6. and 8. verdicts and consistency -------------------------------------------------------


def test_compare_opens_with_a_ranking_and_an_interrupted_compare_writes_what_it_flew(tmp_path, capsys):
    from vtolftc.studies.compare import compare

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ScenarioWarning)
        scn = load_scenario("quad-rotor-fault", ["sim.t_final=14", "faults.onset=1", "faults.rotor_onset=[1,1,1,1]",
                                                 "metrics.settle_time=10", "metrics.recovered_rms=0.05"])  # fmt: skip
    out = compare(scn, ["pid", "rftc", "se3"], tmp_path / "c", progress=lambda *a: None, plots=False)
    text = (tmp_path / "c" / "COMPARE.md").read_text()
    ranked = text[text.index("## Who won") : text.index("## Every metric")]
    rows = [ln.split(" | ")[1] for ln in ranked.splitlines() if ln.startswith("| ") and ln[2].isdigit()]
    ms = {k: r.metrics() for k, r in out.runs.items()}
    rec = sorted((k for k in ms if ms[k]["recovered"]), key=lambda k: ms[k]["pos_err_rms_settled"])
    rest = [k for k in ms if not ms[k]["recovered"]]
    assert rows[: len(rec)] == rec and sorted(rows[len(rec) :]) == sorted(rest) and rec  # recovered first, by RMS
    started = []  # the second run is stopped at its first segment
    part = compare(scn, ["rftc", "se3", "pid"], tmp_path / "p", stop=lambda: len(started) >= 2,
                   progress=lambda line: started.append(line) if line.startswith("[") else None, plots=False)  # fmt: skip
    assert part.interrupted and list(part.runs) == ["rftc", "se3"]
    text = (tmp_path / "p" / "COMPARE.md").read_text()
    assert "**Interrupted**" in text and "not flown: " in text and (tmp_path / "p" / "rftc" / "metrics.json").is_file()


def test_every_key_vtolftc_keys_lists_is_settable(capsys):
    assert main(["keys"]) == EXIT_OK
    listed = [ln.split(" = ")[0] for ln in capsys.readouterr().out.splitlines() if " = " in ln and not ln.startswith("#")]
    from vtolftc.scenario.config import toml_value

    assert "faults.rotor_index" in listed
    flown = load_scenario("quad-rotor-fault").to_dict()
    for key in listed:  # each set to the value it has: no key is refused
        sec, _, name = key.partition(".")
        value = flown.get(sec, {}).get(name, 0) if name else flown[sec]
        load_scenario("quad-rotor-fault", [f"{key}={toml_value(value)}"])
    moved = load_scenario("quad-rotor-fault", ["faults.rotor_index=2"]).faults
    base = load_scenario("quad-rotor-fault").faults
    assert moved.rotor_eps == (base.rotor_eps[2], base.rotor_eps[1], base.rotor_eps[0], base.rotor_eps[3])
    with pytest.raises(ConfigError, match="a rotor index 0 to 3"):
        load_scenario("quad-rotor-fault", ["faults.rotor_index=4"])


def test_rotor_index_refuses_to_move_a_healthy_rotor_one_onto_another_rotors_fault():
    """hexa-rotor-loss loses rotor 2: faults.rotor_index = 3 would swap rotor 1's healthy entries with rotor 4's, and a
    campaign varying it would fly rotor 2's loss in every run; refused, naming the rotor that has the fault. Where
    no rotor has a fault, or rotor 1 has it, the index moves as before."""
    with pytest.raises(ConfigError) as e:
        load_scenario("hexa-rotor-loss", ["faults.rotor_index=3"])
    assert e.value.field == "faults.rotor_index" and "rotor 1 has none (rotor 2 has)" in str(e.value)
    assert load_scenario("hexa-rotor-loss", ["faults.rotor_index=0"]).faults.rotor_mode[1] == "lost"
    lost_first = ["faults.rotor_mode=['lost','ok','ok','ok','ok','ok']", "faults.rotor_index=3"]
    assert load_scenario("hexa-rotor-loss", lost_first).faults.rotor_mode == ("ok", "ok", "ok", "lost", "ok", "ok")
    healthy = ["faults.rotor_mode=[]", "faults.rotor_eps=[0,0,0,0,0,0]", "faults.rotor_index=3"]
    assert set(load_scenario("hexa-rotor-loss", healthy).faults.rotor_mode) == {"ok"}


@pytest.mark.parametrize(
    "args, words",
    [
        (["run", "{f}"], "did you mean 'vehicle'?"),
        (["run", "{b}"], "base = 'airframe-fualt'"),
        (["campaign", "{c}", "--out", "{d}"], "did you mean 'faults.rotor_eps'?"),
        (["campaign", "show", "loe-mp"], "did you mean 'loe-map'?"),
        (["report", "{d}"], "vtolftc campaign report"),
    ],
)
def test_a_typo_or_a_wrong_folder_gets_a_pointer(args, words, tmp_path, capsys):
    files = {
        "f": ("scn.toml", 'base = "airframe-fault"\n[vehcle]\nmass = 1\n'),
        "b": ("base.toml", 'base = "airframe-fualt"\n'),
        "c": ("spec.toml", 'base = "airframe-fault"\n[campaign]\nname = "x"\nruns = 2\ncontrollers = ["rftc"]\n'
              '[campaign.vary]\n"faults.rotor_ep[0]" = { uniform = [0, 0.5] }\n'),  # fmt: skip
    }
    paths = {}
    for k, (name, text) in files.items():
        (tmp_path / name).write_text(text)
        paths[k] = str(tmp_path / name)
    d = tmp_path / "camp"
    _campaign_folder(d)
    paths["d"] = str(d)
    assert main([a.format(**paths) for a in args]) == EXIT_USAGE
    err = [ln for ln in capsys.readouterr().err.splitlines() if not ln.startswith("vtolftc: warning:")]
    assert len(err) == 1 and words in err[0], err


def test_campaign_show_prints_a_shipped_spec_that_loads(tmp_path, capsys):
    from vtolftc.studies.campaign import load_spec

    assert main(["campaign", "show", "rotor-loe-map"]) == EXIT_OK
    (tmp_path / "s.toml").write_text(capsys.readouterr().out)
    assert load_spec(tmp_path / "s.toml").digest == load_spec("rotor-loe-map").digest
