"""What a run leaves behind: scenario.toml that flies the same run, the time series as MATLAB and
Parquet with the CSV's names and units, and a one-page report; bad requests are one line, exit 2."""

import csv

import numpy as np
import pytest

from vtolftc import load_scenario, simulate
from vtolftc.cli import main

SETS = ["--set", "sim.t_final=3", "--set", "faults.onset=1", "--set", "faults.rotor_onset=[1,1,1,1]"]


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "r"
    assert main(["run", "crazyflie-fault", "--out", str(out), "--format", "csv,mat,parquet", *SETS]) == 0
    return out


def test_scenario_toml_flies_the_same_run(run_dir):
    again = simulate(load_scenario(run_dir / "scenario.toml"))
    saved = np.load(run_dir / "timeseries.npz")
    assert np.array_equal(again["p"], saved["p"]) and np.array_equal(again["tau_n"], saved["tau_n"])


def test_mat_and_parquet_hold_the_csv_columns_with_units(run_dir):
    import pyarrow.parquet as pq
    from scipy.io import loadmat

    with open(run_dir / "timeseries.csv") as fh:
        rows = list(csv.reader(fh))
    names, data = rows[0], np.array(rows[1:], dtype=float)
    mat = loadmat(run_dir / "timeseries.mat", squeeze_me=True)
    table = pq.read_table(run_dir / "timeseries.parquet")
    assert table.column_names == names
    for j, n in enumerate(names):
        np.testing.assert_allclose(mat[n], data[:, j], rtol=1e-15, atol=0)
        np.testing.assert_array_equal(table.column(n).to_numpy(), mat[n])
    units = mat["units"]
    assert str(units["p_x"]) == "m, earth frame" and str(units["tau_n_z"]).endswith("N m")


def test_report_is_one_page_of_status_metrics_conditions_and_figures(run_dir):
    assert main(["report", str(run_dir)]) == 0
    text = (run_dir / "REPORT.md").read_text()
    assert "**Status: completed** at t = 3 s" in text and "reached sim.t_final" in text
    assert "| pos_err_peak_after_fault |" in text and "Assumption 1 (16)" in text
    assert "![fig1_trajectory](fig1_trajectory.png)" in text
    # the folder stays vtolftc's: the next run into it replaces everything, REPORT.md included
    assert main(["run", "crazyflie-fault", "--out", str(run_dir), "--no-plots", *SETS]) == 0
    assert not (run_dir / "REPORT.md").exists()


def test_bad_export_requests_are_one_line(tmp_path, capsys):
    assert main(["run", "crazyflie-fault", "--format", "xlsx", "--out", str(tmp_path / "x")]) == 2
    assert "--format = 'xlsx'" in capsys.readouterr().err and not (tmp_path / "x").exists()
    assert main(["report", str(tmp_path)]) == 2
    assert "not a run folder" in capsys.readouterr().err
