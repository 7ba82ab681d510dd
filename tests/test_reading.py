"""What a user reads is right: metric windows and units, numbers for people, reports that match the
run, the first-contact messages (issue: what a user reads must be right)."""

import io
import json
import math
import time
import warnings

import numpy as np
import pytest

from vtolftc import load_scenario, simulate
from vtolftc.cli import TerminalProgress, main
from vtolftc.errors import ScenarioWarning
from vtolftc.io.fmt import value
from vtolftc.scenario.config import to_toml
from vtolftc.sim.metric_defs import METRICS, table
from vtolftc.sim.result import ExitStatus
from vtolftc.studies import campaign_report

# the airframe-fault hover, shortened: onset 2 s, every step logged
SHORT = ["faults.onset=2", "faults.rotor_onset=[2,2,2,2]", "sim.log_dt=0.001"]


def _scn(*sets):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ScenarioWarning)
        return load_scenario("airframe-fault", [*SHORT, *sets])


def test_a_one_sample_window_is_no_rms_and_is_said(recwarn):
    # t_final one step after onset + settle_time: the window holds one sample
    with pytest.warns(ScenarioWarning, match="settled window .* too short"):
        scn = load_scenario("airframe-fault", [*SHORT, "metrics.settle_time=3", "sim.t_final=5.001"])
    m = simulate(scn).metrics()
    assert m["status"] == "completed"
    assert m["pos_err_rms_settled"] is None and m["recovered"] is None
    # 1.9 s of window is still too short (under 2 s); 2.5 s is an RMS
    assert simulate(_scn("metrics.settle_time=3", "sim.t_final=6.9")).metrics()["pos_err_rms_settled"] is None
    assert simulate(_scn("metrics.settle_time=3", "sim.t_final=7.5")).metrics()["pos_err_rms_settled"] is not None


@pytest.mark.parametrize("settle", [1.0, 4.0])
def test_the_settled_rms_is_the_rms_over_its_window_and_moves_with_settle_time(settle):
    r = simulate(_scn(f"metrics.settle_time={settle}", "sim.t_final=9"))
    m = r.metrics()
    t = r.time
    e2 = np.sum(r.pos_err**2, axis=1)
    sel = (t >= 2.0 + settle - 1e-9) & (t > 0)
    assert m["pos_err_rms_settled"] == pytest.approx(math.sqrt(e2[sel].mean()), rel=1e-9)
    peak = np.sqrt(e2[t >= 2.0 - 1e-9]).max()  # the peak keeps its own window, [onset, end]
    assert m["pos_err_peak_after_fault"] == pytest.approx(peak, rel=1e-9)
    about = r.metrics_about()
    assert about["pos_err_rms_settled"]["window_s"] == [pytest.approx(2.0 + settle), 9.0]
    assert about["pos_err_peak_after_fault"]["window_s"] == [2.0, 9.0]
    assert about["pos_err_rms_settled"]["unit"] == "m"


def test_recovered_is_completed_and_under_the_threshold():
    rms = simulate(_scn("sim.t_final=9", "metrics.settle_time=3")).metrics()["pos_err_rms_settled"]
    above = simulate(_scn("sim.t_final=9", "metrics.settle_time=3", f"metrics.recovered_rms={rms * 1.01}"))
    below = simulate(_scn("sim.t_final=9", "metrics.settle_time=3", f"metrics.recovered_rms={rms * 0.99}"))
    assert above.metrics()["recovered"] is True and below.metrics()["recovered"] is False
    stopped = simulate(_scn("sim.t_final=9", "metrics.settle_time=3", "sim.max_pos_err=1e-4"))
    assert stopped.status is ExitStatus.POSITION_ERROR_LIMIT and stopped.metrics()["recovered"] is False


def test_every_metric_is_declared_and_metrics_json_carries_units_and_windows(tmp_path):
    r = simulate(_scn("sim.t_final=6", "metrics.settle_time=2"))
    m = r.metrics()
    assert set(m) <= set(METRICS), set(m) - set(METRICS)
    r.save(tmp_path)
    doc = json.loads((tmp_path / "metrics.json").read_text())
    assert set(doc["about"]) == set(m)
    assert doc["about"]["torque_max_abs_after_1s"]["window_s"] == [1.0, 6.0]
    assert doc["about"]["rotor_cmd_max_after_fault"]["unit"] == "N"


def test_the_metrics_table_in_the_docs_is_the_declaration(capsys):
    from pathlib import Path

    docs = (Path(__file__).resolve().parents[1] / "docs" / "metrics.md").read_text()
    assert table() in docs
    assert main(["metrics"]) == 0
    assert table() in capsys.readouterr().out


def test_numbers_for_people():
    assert value(1.776e-15) == "0"
    assert value([0.3, -0.2, 1.776e-15], "N m") == "[0.3, -0.2, 0] N m"
    assert value(0.0123456, "m") == "0.01235 m"
    assert value(None) == "-" and value(True) == "yes"
    assert value(123456.0) == "1.235e+05"


def test_the_status_prints_its_name():
    assert str(ExitStatus.COMPLETED) == "completed"
    assert f"{ExitStatus.BARRIER_LEFT}" == "barrier_left"
    assert ExitStatus.COMPLETED == 0  # still the exit code's number


def test_a_set_key_marks_the_description():
    plain = load_scenario("airframe-fault")
    moved = load_scenario("airframe-fault", ["faults.onset=15"])
    assert moved.description.startswith(plain.description) and "faults.onset=15" in moved.description
    own = load_scenario("airframe-fault", ["faults.onset=15", 'description="mine"'])
    assert own.description == "mine"


def test_check_exits_3_when_a_condition_fails_and_gives_numbers(capsys):
    assert main(["check", "airframe-fault"]) == 0
    capsys.readouterr()
    assert main(["check", "quad-rotor-fault", "--json"]) == 3
    doc = json.loads(capsys.readouterr().out)
    gain = next(c for c in doc["conditions"] if c["name"] == "(25) gain bound")
    assert gain["holds"] is False
    assert gain["values"]["k_p"] >= gain["values"]["bound"]  # the numbers, as numbers
    assert ">=" in gain["numbers"]  # and the words say what is true


def test_a_report_of_another_law_does_not_list_the_papers_conditions(tmp_path):
    out = tmp_path / "se3"
    assert main(["run", "airframe-fault", "--controller", "se3", "--out", str(out), "--no-plots"]) == 0
    assert main(["report", str(out)]) == 0
    text = (out / "REPORT.md").read_text()
    assert "(25) gain bound" not in text and "se3" in text
    assert "pos_err_rms_settled | " in text and "[20, 30] s" in text  # the window, in the run's seconds


def test_compare_can_be_rerun_after_a_report_inside_it(tmp_path, capsys):
    out = tmp_path / "cmp"
    args = ["compare", "airframe-fault", "--controllers", "rftc,se3", "--out", str(out)]
    args += ["--set", "sim.t_final=14", "--set", "metrics.settle_time=2"]
    assert main(args) == 0
    text = (out / "COMPARE.md").read_text()
    assert "Recovered (completed" in text and "| pos_err_rms_settled | m | [12 s, end] |" in text
    assert main(["report", str(out / "rftc")]) == 0
    assert "folder above" in (out / "rftc" / "REPORT.md").read_text()  # why it holds no figure
    assert main(args) == 0, capsys.readouterr().err


def test_show_prints_the_scenario_as_toml_that_loads_back(tmp_path, capsys):
    assert main(["show", "crazyflie-circle-fault"]) == 0
    text = capsys.readouterr().out
    assert text.splitlines()[0].startswith("# crazyflie-circle-fault") and "<- crazyflie-fault <- airframe-fault" in text
    path = tmp_path / "shown.toml"
    path.write_text(text)
    assert load_scenario(path).to_dict() == load_scenario("crazyflie-circle-fault").to_dict()


def test_keys_lists_the_campaign_rotor_index(capsys):
    assert main(["keys"]) == 0
    out = capsys.readouterr().out
    assert "faults.rotor_index = 0" in out and "metrics.settle_time = 10.0" in out


def test_first_contact_messages(capsys, monkeypatch):
    import vtolftc.cli

    monkeypatch.setattr(vtolftc.cli, "_COMPILE_SAID", False)  # whatever ran before in this process
    stream = _Tty()
    TerminalProgress("x", stream=stream, compiling=True)
    TerminalProgress("x", stream=stream, compiling=True)
    assert stream.getvalue().count("compiling the simulation loop") == 1  # once per process
    quiet = _Tty()
    p = TerminalProgress("run", stream=quiet, after=0.0, compiling=False)
    p(0.5, 10.0)
    assert "left" not in quiet.getvalue()  # no time left before a second of flying is measured
    p.started = (time.perf_counter() - 2.0, 0.0)
    p.last = 0.0
    p(5.0, 10.0)
    assert "s left" in quiet.getvalue() and "ETA" not in quiet.getvalue()


def test_error_wording(capsys, tmp_path):
    assert main(["run", "airframe-fault", "--set", "vehicle.mas=1"]) == 2
    assert "vehicle.mas = 1: no such key; did you mean 'vehicle.mass'?" in capsys.readouterr().err
    assert main(["run", "airframe-faultt"]) == 2
    assert "no preset and no file of that name" in capsys.readouterr().err
    assert main(["campaign", "report"]) == 2
    err = capsys.readouterr().err
    assert "None" not in err and "needs the campaign folder" in err


class _Tty(io.StringIO):
    def isatty(self):
        return True


def test_the_campaign_histogram_counts_what_the_report_counts(tmp_path, monkeypatch):
    import pyarrow as pa

    rows = []
    for i in range(12):
        for c, status, rms in (("rftc", "completed", 0.01 * (i + 1)), ("baseline", "position_error_limit", 80.0)):
            if c == "baseline" and i % 3 == 0:
                status, rms = "completed", 0.5
            rows.append({"run": i, "controller": c, "status": status, "pos_err_rms_settled": rms,
                         "pos_err_peak_after_fault": rms, "thrust_max_over_weight": 1.0,
                         "torque_max_abs_after_1s": [0.1, 0.1, 0.1], "settle_time": 10.0})  # fmt: skip
    table = pa.Table.from_pylist(rows)
    shown, labels = {}, []
    from matplotlib.axes import Axes

    hist = Axes.hist

    def counting(self, x, *args, **kwargs):  # the runs each controller's histogram is drawn from
        shown[kwargs["label"].split(":")[0]] = len(x)
        labels.append(kwargs["label"])
        return hist(self, x, *args, **kwargs)

    monkeypatch.setattr(Axes, "hist", counting)
    from vtolftc.io.mpl import pyplot

    assert campaign_report._histogram(pyplot(), tmp_path, table, 0.1).stat().st_size > 1000
    summ = campaign_report.summary(table, 0.1)
    assert shown == {c: s["completed"] for c, s in summ.items()} == {"rftc": 12, "baseline": 4}
    assert labels == ["rftc: 12 completed (drawn), 0 did not", "baseline: 4 completed (drawn), 8 did not"]


def test_to_toml_holds_the_metrics_section():
    scn = load_scenario("airframe-fault", ["metrics.settle_time=4"])
    assert "[metrics]\nsettle_time = 4.0" in to_toml(scn)


def _grid_table(share):
    """Rows of a 2-key grid campaign whose recovered share at (x, y) is share(x, y) (0 or 1)."""
    import pyarrow as pa

    rows, run = [], 0
    for y in (0.0, 0.5, 0.9):
        for x in (0.0, 0.2, 0.4, 0.6):
            for c in ("rftc", "se3"):
                ok = share(c, x, y)
                rows.append({"run": run, "controller": c, "status": "completed", "pos_err_rms_settled": 0.01 if ok else 1.0,
                             "param.faults.eps": x, "param.faults.eps_tau": y, "settle_time": 10.0})  # fmt: skip
            run += 1
    return pa.Table.from_pylist(rows)


def test_where_each_law_stops_on_a_map_and_its_boundaries_plot(tmp_path, monkeypatch):
    # rftc recovers below eps = 0.4 for eps_tau < 0.9 and nowhere at 0.9; se3 nowhere
    table = _grid_table(lambda c, x, y: c == "rftc" and x < 0.4 and y < 0.9)
    man = {"grid": ["faults.eps", "faults.eps_tau"], "law_bounds": {"eps_bar": 0.35, "eps_bar_tau": 0.5}}
    stops = campaign_report.where_it_stops(table, man, 0.1)
    assert stops["rftc"] == (
        "share < 0.5 at 8 of 12 grid points; the smallest faults.eps where it falls below 0.5: "
        "faults.eps = 0.4 for faults.eps_tau in [0, 0.5]; faults.eps = 0 for faults.eps_tau = 0.9"
    )
    assert stops["se3"].startswith("recovered share < 0.5 at every one of the 12 grid points")
    labels = {}

    def keep(plt, fig, path):
        labels[path.name] = [t.get_text() for ax in fig.axes if ax.get_legend() for t in ax.get_legend().get_texts()]
        plt.close(fig)
        return path

    monkeypatch.setattr(campaign_report, "_save", keep)
    from vtolftc.io.mpl import pyplot

    campaign_report._maps(pyplot(), tmp_path, table, man, 0.1, man["grid"])
    shared = labels["recovery_boundaries.png"]
    assert shared == ["rftc", "se3: below 0.5 everywhere", "law's eps_bar = 0.35", "law's eps_bar_tau = 0.5"]


def test_the_shipped_maps_reach_each_laws_limits():
    from vtolftc.control.registry import CONTROLLERS
    from vtolftc.studies.campaign import load_spec

    loe, rotor = load_spec("loe-map"), load_spec("rotor-loe-map")
    grid = {v.name: v.grid for v in loe.grid_keys}
    assert max(grid["faults.eps"]) == pytest.approx(0.57) and max(grid["faults.eps"]) < 3**-0.5
    assert max(grid["faults.eps_tau"]) == pytest.approx(0.95)
    assert set(loe.controllers) == set(rotor.controllers) == set(CONTROLLERS)
    assert rotor.scenario(0).controller.sizing == "airframe"
    # every run of random-faults has a settled window of at least 5 s
    rf = load_spec("random-faults")
    onset = next(v for v in rf.vary if v.name == "faults.onset")
    assert rf.scenario(0).sim.t_final - (max(onset.args) + 10.0) >= 5.0
