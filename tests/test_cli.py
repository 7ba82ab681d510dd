"""Every command, and every kind of bad input: one line, exit status 2, no traceback."""

import json
import sys

import pytest

from vtolftc.cli import main
from vtolftc.studies.reproduce import report_runs


def test_run_writes_metrics_series_and_figures(tmp_path, capsys):
    rc = main(
        [
            "run",
            "paper-b",
            "--controller",
            "baseline",
            "--set",
            "sim.t_final=2",
            "--set",
            "sim.dt=1e-4",
            "--set",
            "sim.control_dt=1e-4",
            "--out",
            str(tmp_path),
        ]
    )
    assert rc == 0
    m = json.loads((tmp_path / "metrics.json").read_text())
    for key in (
        "status",
        "t_final",
        "dt",
        "control_dt",
        "steps",
        "wall_time_s",
        "steps_per_s",
        "pos_err_final",
        "pos_err_final_xyz",
        "yaw_err_final",
        "pos_err_rms_settled",
        "pos_err_peak_after_fault",
        "thrust_max",
        "torque_max_abs",
        "torque_max_abs_after_1s",
        "torque_reversals_per_s",
        "u_cz_min",
        "theta_abs_max",
    ):
        assert key in m
    assert m["status"] == "completed" and m["steps"] == 20000
    assert (tmp_path / "timeseries.npz").is_file() and (tmp_path / "timeseries.csv").is_file()
    assert (tmp_path / "fig2_position_yaw.png").stat().st_size > 1000


def test_check_reports_the_broken_conditions(capsys):
    assert main(["check", "paper-a", "--json"]) == 3  # the paper's own parameters break its conditions
    out = json.loads(capsys.readouterr().out)
    verdict = {c["name"]: c["holds"] for c in out["conditions"]}
    assert verdict["Assumption 1 (16)"] is True
    assert verdict["(24) first part"] is False  # eps_bar = 0.5 > 0.366
    assert verdict["(29) initial pitch"] is False  # theta_c(0) = 0.911 rad
    assert (
        main(
            [
                "check",
                "paper-a",
                "--set",
                "controller.eps_bar=0.2",
                "--set",
                "controller.rho_p=[0.5,0.5,0.5]",
                "--set",
                "controller.k_p=0.5",
                "--json",
            ]
        )
        == 3  # Assumptions 1-2 fail with these bounds: check exits 3 while any condition does
    )
    ok = {c["name"]: c["holds"] for c in json.loads(capsys.readouterr().out)["conditions"]}
    assert ok["(24) first part"] and ok["(24) second part"] and ok["(25) gain bound"] and not ok["Assumption 1 (16)"]


def test_presets_and_keys(capsys):
    assert main(["presets"]) == 0
    assert "paper-a" in capsys.readouterr().out
    assert main(["keys"]) == 0
    assert "controller.eps_bar" in capsys.readouterr().out


@pytest.mark.parametrize(
    "args, fragment",
    [
        (["--set", "sim.t_fnal=3"], "did you mean 'sim.t_final'"),
        (["--set", "sim.t_final=abc"], "sim.t_final"),
        (["--set", "vehicle.mass=0"], "vehicle.mass"),
        (["--set", "vehicle.inertia=[1,-1,1]"], "positive definite"),
        (["--set", "faults.eps=1.2"], "faults.eps"),
        (["--set", "controller.eps_bar=0.6"], "(23b)"),
        (["--set", "controller.eps_bar_tau=1"], "(28b)"),
        (["--set", "sim.dt=0"], "sim.dt"),
        (["--set", "sim.control_dt=1.5e-5"], "whole multiple of sim.dt"),
        (["--set", "sim.t_final=nan"], "finite"),
        (["--set", "controller.k_p=inf"], "finite"),
        (["--set", "faults.T_d='t*sin(t)'"], "faults.T_d"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(args, fragment, capsys):
    rc = main(["run", "paper-a", "--no-plots", *args])
    err = capsys.readouterr().err
    assert rc == 2
    assert fragment in err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_malformed_toml_and_missing_file(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[sim\nt_final = 3")
    assert main(["run", str(bad)]) == 2
    assert "valid TOML" in capsys.readouterr().err
    assert main(["check", str(tmp_path / "nope.toml")]) == 2
    assert "nope.toml': no such file" in capsys.readouterr().err
    typo = tmp_path / "typo.toml"
    typo.write_text("[controler]\nk_p = 1\n")
    assert main(["check", str(typo)]) == 2
    assert "did you mean 'controller" in capsys.readouterr().err


def test_reproduce_writes_figures_report_and_metrics(tmp_path, capsys, monkeypatch):
    """The main job end to end (about 45 s): Figs. 1-5, every run's metrics, check, REPORT.md. Its
    animation with 10 frames rather than 100 (a quarter of the job's time; test_animate checks the frames)."""
    from vtolftc.studies import reproduce

    monkeypatch.setattr(reproduce, "REPORT_GIF_FRAMES", 10)
    # one run at a time: the suite's workers use every core already (runs on threads: test_flights.py)
    assert main(["reproduce", "--out", str(tmp_path), "--threads", "1"]) == 0
    assert (tmp_path / "figures" / "fig10_quad_rotor_fault.gif").stat().st_size > 1000
    for stem in (
        "fig1_trajectory",
        "fig2_position_yaw",
        "fig3_velocity_error",
        "fig4_force_torque",
        "fig5_z_comparison",
    ):
        assert (tmp_path / "figures" / f"{stem}.png").stat().st_size > 1000
        assert (tmp_path / "figures" / f"{stem}.pdf").is_file()
    report = (tmp_path / "REPORT.md").read_text()
    assert "(29) initial pitch" in report and "**NO**" in report
    a = json.loads((tmp_path / "paper-a_rftc" / "metrics.json").read_text())
    assert a["status"] == "completed" and a["pos_err_final"] < 1e-2
    b = json.loads((tmp_path / "paper-b_baseline" / "metrics.json").read_text())
    assert b["pos_err_final_xyz"][2] < -1.0  # the baseline sinks after the fault
    assert f"[{len(report_runs())}/{len(report_runs())}]" in capsys.readouterr().out


def test_check_says_at_a_terminal_that_it_compiles_the_step_first(monkeypatch):
    """On a fresh install ``check`` compiles the controllers' step for about a minute: at a terminal it says so
    first, in one line; with the step compiled, or to a stream that is not a terminal, it says nothing."""
    import io

    import vtolftc._jit as jit
    from vtolftc import cli

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    for compiled, stream, said in [(False, Terminal(), 1), (True, Terminal(), 0), (False, io.StringIO(), 0)]:
        monkeypatch.setattr(jit, "is_compiled", lambda function="sim.loop._run_loop_impl", c=compiled: c)
        monkeypatch.setattr(sys, "stderr", stream)
        cli._say_if_compiling_the_step()
        assert stream.getvalue().count("compiling the controllers' step") == said
