"""Campaigns: sampled runs reproducible from (seed, i), stored in Parquet chunks that survive a kill,
resumed to exactly the full set of rows, reported with figures that match the rows."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from vtolftc import ConfigError
from vtolftc.cli import main
from vtolftc.errors import OutputError
from vtolftc.studies.campaign import load_spec, read_rows, run_campaign
from vtolftc.studies.campaign_report import report, summary

COMPILED_BATCH = True  # flies the batch engine (conftest._compiled_once)

SPEC = """
base = "practical-b"
[campaign]
name = "tiny"
runs = {runs}
seed = 5
controllers = ["rftc", "baseline"]
recovered_rms = 0.05
set = ["sim.t_final=13", "faults.onset=1", "sim.log_dt=0.1"]  # after-fault window: [11 s, 13 s]
[campaign.vary]
"faults.eps" = {{ uniform = [0.0, 0.5] }}
"faults.eps_tau[2]" = {{ values = [0.0, 0.6] }}
"initial.position" = {{ choice = [[-0.2, 0.1, 4.9], [0.3, 0.0, 5.2]] }}
"disturbance.scale" = {{ normal = [1.0, 0.5], truncate = [0.0, 2.0] }}
"""


def _spec(tmp_path: Path, runs: int = 3, text: str | None = None) -> Path:
    p = tmp_path / f"spec{runs}.toml"
    p.write_text(text or SPEC.format(runs=runs))
    return p


def _brief_spec(tmp_path: Path) -> Path:
    """SPEC flown for 0.1 s: what the chunk bookkeeping tests need (rows, not recoveries), and quick
    enough to fly with numba's JIT off (the mutation copies do)."""
    sets = '"sim.t_final=13", "faults.onset=1", "sim.log_dt=0.1"'
    text = SPEC.format(runs=3).replace(sets, '"sim.t_final=0.1", "faults.onset=0.05", "sim.log_dt=0.01"')
    assert text != SPEC.format(runs=3)
    return _spec(tmp_path, text=text)


def _rows(out: Path) -> list[dict]:
    skip = {"wall_time_s", "steps_per_s", "compile_time_s"}
    return [{k: v for k, v in r.items() if k not in skip} for r in read_rows(out).to_pylist()]


def test_rows_depend_only_on_seed_and_run_not_on_threads_or_chunks(tmp_path):
    spec = load_spec(_spec(tmp_path))
    assert spec.total == 6  # 3 samples at each of 2 grid points
    assert spec.params(4) == load_spec(_spec(tmp_path)).params(4)
    a = run_campaign(spec, tmp_path / "a", threads=1, chunk_runs=6)
    b = run_campaign(spec, tmp_path / "b", chunk_runs=2)
    assert (a.flown_chunks, b.flown_chunks) == (1, 3)
    ra, rb = _rows(tmp_path / "a"), _rows(tmp_path / "b")
    assert ra == rb and len(ra) == 12
    assert sorted({(r["run"], r["controller"]) for r in ra}) == sorted(
        (i, c) for i in range(6) for c in ("rftc", "baseline")
    )
    # paired: both controllers flew the same sampled scenario
    for i in range(6):
        pair = [r for r in ra if r["run"] == i]
        assert pair[0]["param.faults.eps"] == pair[1]["param.faults.eps"]
    assert {r["param.faults.eps_tau[2]"] for r in ra} == {0.0, 0.6}
    again = run_campaign(spec, tmp_path / "b")  # a rerun flies nothing
    assert again.flown_chunks == 0 and again.kept_chunks == 3


def test_the_lanes_engine_gives_the_scalar_engines_rows_to_the_bit_and_a_resume_may_mix_them(tmp_path):
    """As Python (NUMBA_DISABLE_JIT=1: the lanes' blocks are not compiled by the suite), the brief spec's
    6 runs x 2 controllers, all flown in lanes (``lane_reason`` None), in chunks of 2: every row equal
    to the scalar engine's; a campaign begun on one engine and resumed on the other holds the same rows.
    An unknown engine is refused before the folder is made."""
    spec_path = _brief_spec(tmp_path)
    code = (
        "import sys, json; from vtolftc.studies.campaign import load_spec, run_campaign\n"
        "from vtolftc.sim.lane_batch import lane_reason; from vtolftc.sim.packing import pack_run\n"
        "spec = load_spec(sys.argv[1]); out = sys.argv[2]\n"
        "print(json.dumps([lane_reason(pack_run(spec.scenario(i).with_controller(c), c))\n"
        "                  for i in range(spec.total) for c in spec.controllers]))\n"
        "run_campaign(spec, out + '/scalar', chunk_runs=2)\n"
        "run_campaign(spec, out + '/lanes', chunk_runs=2, engine='lanes')\n"
        "import shutil, pathlib; shutil.copytree(out + '/scalar', out + '/mixed')\n"
        "for p in sorted(pathlib.Path(out + '/mixed/chunks').glob('chunk-*.parquet'))[1:]: p.unlink()\n"
        "res = run_campaign(spec, out + '/mixed', engine='lanes')\n"
        "print(json.dumps([res.kept_chunks, res.flown_chunks]))\n"
    )
    done = subprocess.run([sys.executable, "-c", code, str(spec_path), str(tmp_path)], capture_output=True, text=True,
                          env=dict(os.environ, NUMBA_DISABLE_JIT="1"), timeout=600)  # fmt: skip
    assert done.returncode == 0, done.stderr[-3000:]
    reasons = json.loads(done.stdout.strip().splitlines()[0])
    assert len(reasons) == 12 and reasons == [None] * 12  # every run flew in lanes
    scalar = _rows(tmp_path / "scalar")
    assert len(scalar) == 12 and scalar == _rows(tmp_path / "lanes")
    assert json.loads(done.stdout.strip().splitlines()[1]) == [1, 2]  # one chunk of the scalar engine kept
    assert _rows(tmp_path / "mixed") == scalar
    with pytest.raises(ConfigError, match=r"engine.*'vector'.*one of 'scalar', 'lanes'"):
        run_campaign(load_spec(spec_path), tmp_path / "never", engine="vector")
    assert not (tmp_path / "never").exists()


def test_a_campaign_killed_with_sigkill_resumes_to_exactly_the_full_set(tmp_path):
    spec_path = _spec(tmp_path, runs=24)
    out = tmp_path / "killed"
    code = (
        "import sys; from vtolftc.studies.campaign import load_spec, run_campaign; "
        "run_campaign(load_spec(sys.argv[1]), sys.argv[2], chunk_runs=4)"
    )
    proc = subprocess.Popen([sys.executable, "-c", code, str(spec_path), str(out)], start_new_session=True)
    chunks = out / "chunks"
    t0 = time.time()
    while time.time() - t0 < 240 and len(list(chunks.glob("chunk-*.parquet"))) < 2:
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    kept = len(list(chunks.glob("chunk-*.parquet")))
    assert 2 <= kept < 12  # killed part way
    res = run_campaign(load_spec(spec_path), out)
    assert res.kept_chunks == kept and res.flown_chunks == 12 - kept
    rows = _rows(out)
    assert len(rows) == 96 and len({(r["run"], r["controller"]) for r in rows}) == 96  # 0 lost, 0 duplicated
    clean = tmp_path / "clean"
    run_campaign(load_spec(spec_path), clean, chunk_runs=4)
    assert rows == _rows(clean)


def test_report_recovery_rates_match_the_rows(tmp_path):
    spec = load_spec(_spec(tmp_path))
    out = tmp_path / "r"
    run_campaign(spec, out)
    path = report(out)
    text = path.read_text()
    rows = read_rows(out).to_pylist()
    for c in ("rftc", "baseline"):
        mine = [r for r in rows if r["controller"] == c]
        rec = sum(1 for r in mine if r["status"] == "completed" and r["pos_err_rms_settled"] < 0.05)
        done = sum(1 for r in mine if r["status"] == "completed")
        assert f"| {c} | 6 | {done} | {rec} | {100 * rec / 6:.1f} % |" in text
        # each row's own verdict is the campaign's threshold's (0.05 m), not the base preset's (0.1 m)
        assert all(r["recovered_rms"] == 0.05 for r in mine)
        assert [r["recovered"] for r in mine] == [r["status"] == "completed" and r["pos_err_rms_settled"] < 0.05
                                                  for r in mine]  # fmt: skip
    s = summary(read_rows(out), 0.05)
    assert s["rftc"]["runs"] == 6 and "win rate" in text
    assert (out / "rms_histogram.png").stat().st_size > 1000 and (out / "recovery_map.png").exists() is False
    cols = read_rows(out).column_names
    for c in ("run", "seed", "controller", "status", "param.faults.eps", "pos_err_rms_settled", "t_end"):
        assert c in cols
    assert json.loads((out / "summary.json").read_text())["paired"]["baseline"]["wins"] >= 0


def test_a_corrupt_chunk_is_named_and_flown_again(tmp_path):
    spec = load_spec(_brief_spec(tmp_path))
    out = tmp_path / "c"
    run_campaign(spec, out, chunk_runs=2)
    before = _rows(out)
    (out / "chunks" / "chunk-000001.parquet").write_bytes(b"PAR1 not really")
    res = run_campaign(spec, out)
    assert res.flown_chunks == 1 and "chunk-000001.parquet was corrupt" in res.notes[0]
    assert _rows(out) == before


def test_a_chunk_short_of_rows_is_flown_again(tmp_path):
    """A chunk that reads but holds fewer rows than its runs x controllers (a writer cut short) is not kept."""
    import pyarrow.parquet as pq

    spec = load_spec(_brief_spec(tmp_path))
    out = tmp_path / "c"
    run_campaign(spec, out, chunk_runs=2)
    before = _rows(out)
    path = out / "chunks" / "chunk-000001.parquet"
    pq.write_table(pq.read_table(path).slice(0, 1), path)
    res = run_campaign(spec, out)
    assert res.flown_chunks == 1 and "1 rows" in res.notes[0]
    assert _rows(out) == before


BAD = [
    ('"faults.nope" = { uniform = [0, 1] }', "campaign.vary.faults.nope"),
    ('"faults.eps" = { uniform = [0.5, 0.1] }', "lo <= hi"),
    ('"faults.eps" = { normal = [0.1, -1] }', "sigma >= 0"),
    ('"faults.eps" = { linspace = [0, 1, 0] }', "whole n >= 1"),
    ('"faults.eps" = { values = [] }', "non-empty"),
    ('"faults.clock" = { uniform = [0, 1] }', "faults.clock"),
    ('"faults.eps" = { gauss = [0, 1] }', "one of uniform"),
    ('"sensors.seed" = { integers = [5, 1] }', "two whole numbers with lo <= hi"),
    ('"sensors.seed" = { integers = [0, 1.5] }', "two whole numbers with lo <= hi"),
]


def test_integers_give_each_run_a_whole_number_within_both_ends():
    spec = load_spec("fdi-false-alarms")
    seeds = [spec.params(i)["sensors.seed"] for i in range(200)]
    assert all(isinstance(v, int) and 0 <= v <= 1_000_000 for v in seeds)
    assert len(set(seeds)) == 200  # each run its own noise
    assert seeds == [spec.params(i)["sensors.seed"] for i in range(200)]  # from (seed, i) alone


@pytest.mark.parametrize("line, words", BAD)
def test_bad_specs_are_one_clear_error(tmp_path, line, words, capsys):
    text = SPEC.format(runs=2).split("[campaign.vary]")[0] + "[campaign.vary]\n" + line + "\n"
    with pytest.raises(ConfigError, match=words.replace("[", r"\[")):
        load_spec(_spec(tmp_path, text=text))
    assert main(["campaign", str(_spec(tmp_path, text=text)), "--out", str(tmp_path / "x")]) == 2
    assert not (tmp_path / "x").exists()  # nothing written


def test_runs_must_be_positive_and_a_folder_of_another_campaign_is_refused(tmp_path):
    with pytest.raises(ConfigError, match="campaign.runs"):
        load_spec(_spec(tmp_path, text=SPEC.format(runs=0)))
    out = tmp_path / "one"
    run_campaign(load_spec(_spec(tmp_path, runs=1)), out)
    with pytest.raises(OutputError, match="holds campaign"):
        run_campaign(load_spec(_spec(tmp_path, runs=2)), out)
    (tmp_path / "foreign").mkdir()
    (tmp_path / "foreign" / "notes.txt").write_text("mine")
    with pytest.raises(OutputError, match="holds files"):
        run_campaign(load_spec(_spec(tmp_path, runs=1)), tmp_path / "foreign")


def test_a_dask_localcluster_gives_the_same_rows_as_the_local_engine(tmp_path):
    pytest.importorskip("distributed")
    from vtolftc.studies.campaign import dask_client

    spec = load_spec(_spec(tmp_path))
    run_campaign(spec, tmp_path / "here", chunk_runs=2)
    client = dask_client(workers=2)
    try:
        res = run_campaign(spec, tmp_path / "dask", chunk_runs=2, client=client, keep_series=1)
    finally:
        client.close()
    assert res.flown_chunks == 3
    assert _rows(tmp_path / "dask") == _rows(tmp_path / "here")  # keeping series changes no row
    kept = sorted(p.name for p in (tmp_path / "dask" / "series").iterdir())  # sent back by the workers
    assert kept == ["run-000000-baseline", "run-000000-rftc"]


def test_an_unreachable_scheduler_is_one_clear_error(tmp_path):
    pytest.importorskip("distributed")
    spec = _spec(tmp_path)
    assert main(["campaign", str(spec), "--out", str(tmp_path / "x"), "--scheduler", "tcp://127.0.0.1:9"]) == 2


def test_every_choice_is_checked_before_anything_flies(tmp_path):
    text = (
        SPEC.format(runs=2).split("[campaign.vary]")[0] + '[campaign.vary]\n"faults.onset" = { choice = [0.5, "x"] }\n'
    )
    with pytest.raises(ConfigError, match=r"campaign.vary.faults.onset.choice\[1\]"):
        load_spec(_spec(tmp_path, text=text))


def test_rotor_index_moves_rotor_ones_faults_and_inertia_scale_scales_the_model(tmp_path):
    text = SPEC.format(runs=8).split("[campaign.vary]")[0] + (
        "[campaign.vary]\n"
        '"faults.rotor_index" = { choice = [0, 1, 2, 3] }\n'
        '"controller.model_inertia_scale" = { uniform = [0.7, 1.3] }\n'
    )
    text = text.replace('set = ["sim.t_final=13"', 'set = ["faults.rotor_eps=[0.3, 0, 0, 0.1]", "sim.t_final=13"')
    spec = load_spec(_spec(tmp_path, text=text))
    seen = set()
    for i in range(spec.total):
        p = spec.params(i)
        j = p["faults.rotor_index"]
        scn = spec.scenario(i)
        eps = list(scn.faults.rotor_eps)
        expect = [0.0, 0.0, 0.0, 0.1] if j != 3 else [0.1, 0.0, 0.0, 0.3]
        if j != 3:
            expect[j] = 0.3
        assert eps == expect  # rotor 1's fault swapped with rotor j's
        assert scn.model_vehicle().J[0, 0] == pytest.approx(4.856e-3 * p["controller.model_inertia_scale"])
        assert scn.vehicle.J[0, 0] == 4.856e-3  # the plant keeps its own
        seen.add(j)
    assert len(seen) >= 3
    with pytest.raises(ConfigError, match="rotor indices"):
        load_spec(_spec(tmp_path, text=text.replace("choice = [0, 1, 2, 3]", "choice = [0, 4]")))


def test_keep_series_writes_run_folders_whose_metrics_are_their_rows(tmp_path, capsys):
    out = tmp_path / "kept"
    assert main(["campaign", str(_spec(tmp_path)), "--out", str(out), "--keep-series", "2", "--no-report"]) == 0
    assert "whole series of runs 0..1" in capsys.readouterr().out
    folders = sorted(p.name for p in (out / "series").iterdir())
    assert folders == [f"run-{i:06d}-{c}" for i in (0, 1) for c in ("baseline", "rftc")]
    rows = {(r["run"], r["controller"]): r for r in read_rows(out).to_pylist()}
    for i in (0, 1):
        for c in ("rftc", "baseline"):
            d = out / "series" / f"run-{i:06d}-{c}"
            m = json.loads((d / "metrics.json").read_text())
            for k, v in m.items():
                if k not in ("scenario", "wall_time_s", "steps_per_s", "compile_time_s", "about"):
                    assert rows[(i, c)][k] == v, (i, c, k)
            t = np.load(d / "timeseries.npz")["t"]  # the whole run, at sim.log_dt, not the tail ring
            assert t[0] == 0.0 and t[-1] == pytest.approx(13.0) and len(t) == 131
            assert (d / "timeseries.parquet").is_file() and (d / "scenario.toml").is_file()
    assert main(["report", str(out / "series" / "run-000001-rftc")]) == 0  # a run folder like any other


def test_keep_series_must_be_a_count(tmp_path, capsys):
    assert main(["campaign", str(_spec(tmp_path)), "--out", str(tmp_path / "x"), "--keep-series", "-1"]) == 2
    assert "--keep-series" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_a_dask_worker_killed_mid_chunk_loses_only_that_chunk(tmp_path):
    pytest.importorskip("distributed")
    from vtolftc.studies.campaign import dask_client

    spec = load_spec(_spec(tmp_path, runs=6))  # 12 runs, 6 chunks of 2
    run_campaign(spec, tmp_path / "here", chunk_runs=2)
    client = dask_client(workers=2)
    killed = []

    def kill_a_busy_worker(done, total, failed, elapsed):
        if killed:
            return
        busy = [w for w, tasks in client.processing().items() if tasks]
        if busy:
            pid = client.run(os.getpid, workers=busy[:1])[busy[0]]
            os.kill(pid, signal.SIGKILL)  # its chunk is lost with it
            killed.append(pid)

    try:
        res = run_campaign(spec, tmp_path / "dask", chunk_runs=2, client=client, progress=kill_a_busy_worker)
    finally:
        client.close()
    assert killed, "no worker was busy when the first chunk came back"
    assert res.flown_chunks == 6 and not res.interrupted
    assert _rows(tmp_path / "dask") == _rows(tmp_path / "here")  # the lost chunk was flown again, once


def test_runs_that_end_before_the_after_fault_window_are_named_in_the_report(tmp_path, capsys):
    text = SPEC.format(runs=1).replace('"faults.onset=1"', '"faults.onset=5"')  # window [15 s, 13 s]: empty
    out = tmp_path / "short"
    assert main(["campaign", str(_spec(tmp_path, text=text)), "--out", str(out)]) == 0
    assert "settled window" in capsys.readouterr().err  # warned before flying
    rows = read_rows(out).to_pylist()
    done = {c: sum(r["status"] == "completed" for r in rows if r["controller"] == c) for c in ("rftc", "baseline")}
    assert done["rftc"] > 0 and all(r["pos_err_rms_settled"] is None for r in rows)
    summ = summary(read_rows(out), 0.05)
    assert {c: summ[c]["no_window"] for c in done} == done and summ["rftc"]["recovered"] == 0
    assert "window [onset + 10 s, t_final] was empty or too short" in (out / "REPORT.md").read_text()


def test_cvar95_is_the_mean_of_the_worst_five_percent_not_one_percentile():
    from vtolftc.studies.campaign_report import cvar95

    assert cvar95(np.arange(1.0, 101.0)) == 98.0  # mean of 96..100; the 95th percentile alone is 95.05
    assert cvar95(np.arange(1.0, 41.0)) == 39.5  # 2 of 40 values: 39 and 40
    assert cvar95(np.array([3.0, np.nan, 1.0, np.inf])) == 3.0  # the finite values only, at least one of them
    assert np.isnan(cvar95(np.array([np.nan])))


def test_paired_wins_are_decided_on_recovered_first():
    import pyarrow as pa

    from vtolftc.studies.campaign_report import paired

    # run: (a's status, a's RMS), (b's status, b's RMS); threshold 0.1 m
    runs = [
        (("completed", 0.02), ("completed", 0.05)),  # both recovered: a's lower RMS wins
        (("completed", 50.0), ("position_error_limit", None)),  # neither recovered: both failed, not a win
        (("completed", 0.5), ("completed", 0.08)),  # only b recovered: b wins although both completed
        (("omega_limit", None), ("completed", 0.09)),  # only b recovered
        (("completed", 0.03), ("completed", 0.03)),  # a tie of equal RMS
    ]
    rows = {"controller": [], "run": [], "status": [], "pos_err_rms_settled": []}
    for i, pair in enumerate(runs):
        for c, (st, rms) in zip("ab", pair, strict=True):
            rows["controller"].append(c)
            rows["run"].append(i)
            rows["status"].append(st)
            rows["pos_err_rms_settled"].append(rms)
    p = paired(pa.table(rows), "a", 0.1)["b"]
    assert (p["wins"], p["losses"], p["ties"], p["both_failed"]) == (1, 2, 1, 1)
    assert p["win_rate"] == pytest.approx(1 / 3)


def test_a_later_controllers_own_metrics_reach_its_rows(tmp_path):
    """ftc after rftc: the rows keep ftc's detector metrics (fdi_*), which rftc's rows do not have, and rftc's
    law-internal ones (u_cz_min), which ftc's are None in: a column for every metric any controller reports."""
    text = SPEC.format(runs=1).replace('controllers = ["rftc", "baseline"]', 'controllers = ["rftc", "ftc"]')
    text = text.replace('base = "practical-b"', 'base = "rotor-loss"').replace(
        '"faults.eps" = { uniform = [0.0, 0.5] }', '"faults.rotor_index" = { values = [0, 2] }')
    text = text.replace('"faults.eps_tau[2]" = { values = [0.0, 0.6] }\n', "").replace(
        '"sim.t_final=13", "faults.onset=1"', '"sim.t_final=13", "faults.onset=1", "metrics.settle_time=5"')
    out = tmp_path / "c"
    run_campaign(load_spec(_spec(tmp_path, text=text)), out, threads=1)
    rows = _rows(out)
    ftc = [r for r in rows if r["controller"] == "ftc"]
    rftc = [r for r in rows if r["controller"] == "rftc"]
    assert len(ftc) == 2 and all(r["fdi_rotor"] == 1 + r["param.faults.rotor_index"] for r in ftc)
    assert all(r["fdi_detected_t"] is None and r["u_cz_min"] is not None for r in rftc)
    assert all(r["u_cz_min"] is None for r in ftc)


def test_refused_runs_are_counted_apart_with_their_reason_and_in_no_rate(tmp_path, capsys):
    # a run whose sampled scenario is not allowed flies no law: it counted as a failure of every law (16.7 %
    # recovered, "both failed" in the pairs, "where each law stops" at the refused value) and no line said why
    sets = '"sim.t_final=13", "faults.onset=1", "sim.log_dt=0.1"'
    text = SPEC.format(runs=2).replace(sets, '"sim.t_final=0.1", "faults.onset=0.05", "sim.log_dt=0.01"')
    text = text.replace('"faults.eps" = { uniform = [0.0, 0.5] }', '"faults.eps" = { values = [0.2, 1.5] }')
    assert "1.5" in text
    out = tmp_path / "r"
    assert main(["campaign", str(_spec(tmp_path, text=text)), "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "UserWarning" not in err and not (out / "recovery_map.png").exists()  # one eps flown: no map to draw
    assert "vtolftc: warning: 4 of 8 runs were refused, so no law flew them" in err and "faults.eps = 1.5" in err
    rows = read_rows(out).to_pylist()
    gone = sorted({r["run"] for r in rows if r["status"] == "invalid"})
    assert len(gone) == 4 and all(r["param.faults.eps"] == 1.5 for r in rows if r["run"] in gone)
    report_text = (out / "REPORT.md").read_text()
    assert "**Refused:** 4 of 8 runs" in report_text and "faults.eps = 1.5: a loss of efficiency in [0, 1)" in report_text
    for c in ("rftc", "baseline"):  # the table's runs are the 4 flown; none refused among its statuses
        assert f"| {c} | 4 |" in report_text and "invalid" not in report_text.split("End statuses:")[1]
    said = json.loads((out / "summary.json").read_text())
    assert said["refused"]["runs"] == 4 and said["refused"]["reasons"][0]["runs"] == gone
    assert said["paired"]["baseline"]["both_failed"] + said["paired"]["baseline"]["wins"] + said["paired"]["baseline"][
        "losses"] + said["paired"]["baseline"]["ties"] == 4  # fmt: skip
    # a folder of refused runs alone (its chunks cut to them): the reasons are the whole report
    import pyarrow.compute as pc
    import pyarrow.parquet as pq

    for path in (out / "chunks").glob("chunk-*.parquet"):
        t = pq.read_table(path)
        pq.write_table(t.filter(pc.equal(t.column("status"), "invalid")), path)
    only = report(out).read_text()
    assert "**Refused:** 4 of 4 runs" in only and "Recovered" not in only
    assert json.loads((out / "summary.json").read_text())["refused"]["runs"] == 4
