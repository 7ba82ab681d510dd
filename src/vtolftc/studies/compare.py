"""``vtolftc compare``: one scenario flown by several controllers, side by side.

Every controller flies the same scenario (same vehicle, faults, disturbance, reference). Each
run keeps its own outputs in ``DIR/<controller>/``; ``DIR/COMPARE.md`` holds one table of the
metrics side by side and the overlay figures (position error, demanded torque, rotor commands).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..base.outputs import OutputFolder, folder_name, write_text, writer
from ..control import python_spec
from ..control.registry import spec as controller_spec
from ..io import plots
from ..io.fmt import value as fmt_value
from ..scenario.config import Scenario
from ..sim.callback import check_protocol, controller_name, is_import_path, load_controller
from ..sim.metric_defs import METRICS, window_text
from ..sim.result import SimulationResult
from ..sim.run import simulate
from .flights import fly_runs

TABLE_KEYS = (
    "status",
    "recovered",
    "t_end",
    "pos_err_rms_settled",
    "pos_err_peak_after_fault",
    "alt_drop_max_after_fault",
    "pos_err_final",
    "yaw_err_final",
    "thrust_max_over_weight",
    "torque_max_abs_after_1s",
    "torque_reversals_per_s",
    "rotor_utilisation_max_after_fault",
    "rotor_saturation_fraction",
    "rotor_saturation_fraction_after_1s",
    "unallocated_max_abs_after_fault",
    "u_cz_min",
    "barrier_left_steps",
    "steps_per_s",
)


@dataclass(frozen=True)
class CompareOutcome:
    runs: dict[str, SimulationResult]
    table: str
    interrupted: bool


def table(runs: dict[str, SimulationResult]) -> str:
    """The metrics of every run side by side, as a Markdown table: each metric's unit and window
    beside its name (``sim.metric_defs``), 4 significant digits."""
    ms = {k: r.metrics() for k, r in runs.items()}
    undefined = {k: r.undefined_metrics() for k, r in runs.items()}
    scn = next(iter(runs.values())).scenario
    onset, settle = scn.faults.first_onset(), scn.metrics.settle_time
    lines = ["| metric | unit | window | " + " | ".join(ms) + " |", "|---|---|---|" + "---|" * len(ms)]
    for key in TABLE_KEYS:
        if any(key in m and key not in undefined[k] for k, m in ms.items()):
            d = METRICS[key]
            cells = ("not defined" if key in undefined[k] else fmt_value(m.get(key)) for k, m in ms.items())
            lines.append(f"| {key} | {d.unit} | {window_text(d.window, onset, settle)} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def verdicts(runs: dict[str, SimulationResult]) -> str:
    """Which runs recovered, in words, with the window and threshold that say so."""
    any_run = next(iter(runs.values()))
    scn = any_run.scenario
    ms = {k: r.metrics() for k, r in runs.items()}
    w0 = scn.faults.first_onset() + scn.metrics.settle_time
    rec = [k for k, m in ms.items() if m["recovered"] is True]
    failed = [f"{k} ({m['status']})" for k, m in ms.items() if m["status"] != "completed"]
    off = [f"{k} ({fmt_value(m['pos_err_rms_settled'], 'm')})" for k, m in ms.items()
           if m["status"] == "completed" and m["recovered"] is False]  # fmt: skip
    unknown = [k for k, m in ms.items() if m["recovered"] is None]
    parts = [f"Recovered (completed, and the RMS of |p - p_r| over [{w0:g} s, end] below "
             f"metrics.recovered_rms = {scn.metrics.recovered_rms:g} m): {', '.join(rec) or 'none'}."]  # fmt: skip
    if off:
        parts.append(f"Completed but not recovered: {', '.join(off)}.")
    if failed:
        parts.append(f"Ended early: {', '.join(failed)}.")
    if unknown:
        parts.append(f"No settled window (the run is too short for one): {', '.join(unknown)}.")
    return " ".join(parts).replace("|p - p_r|", "\\|p - p_r\\|") + "\n"


def ranking(runs: dict[str, SimulationResult]) -> str:
    """Who won, as a Markdown table: the recovered runs by settled RMS with their margin below
    ``metrics.recovered_rms``, then the completed runs that did not recover (by settled RMS), then
    the runs that ended early (the latest end first), each with its status and time."""
    scn = next(iter(runs.values())).scenario
    thr = scn.metrics.recovered_rms
    ms = {k: r.metrics() for k, r in runs.items()}
    inf = float("inf")

    def rms(m):
        v = m.get("pos_err_rms_settled")
        return inf if v is None else v

    rec = sorted((k for k, m in ms.items() if m["recovered"] is True), key=lambda k: rms(ms[k]))
    done = sorted((k for k, m in ms.items() if m["status"] == "completed" and m["recovered"] is not True),
                  key=lambda k: rms(ms[k]))  # fmt: skip
    early = sorted((k for k, m in ms.items() if m["status"] != "completed"), key=lambda k: -ms[k]["t_end"])
    w0 = scn.faults.first_onset() + scn.metrics.settle_time
    lines = [
        f"| rank | controller | verdict | RMS of \\|p - p_r\\| over [{w0:g} s, end] | margin to recovered_rms = {thr:g} m |",
        "|---|---|---|---|---|",
    ]
    for i, k in enumerate(rec + done + early, 1):
        m = ms[k]
        v = m.get("pos_err_rms_settled")
        if k in rec:
            verdict, margin = "recovered", f"{fmt_value(thr - v, 'm')} below ({thr / v:.3g}x)" if v > 0 else "-"
        elif k in done:
            verdict = "completed, not recovered" if v is not None else "completed, no settled window"
            margin = f"{fmt_value(v - thr, 'm')} above" if v is not None else "-"
        else:
            verdict, margin = f"ended early: {m['status']} at t = {m['t_end']:.4g} s", "-"
            v = None
        lines.append(f"| {i} | {k} | {verdict} | {fmt_value(v, 'm') if v is not None else '-'} | {margin} |")
    return "\n".join(lines) + "\n"


def compare(
    scenario: Scenario,
    controllers: list,
    out_dir: str | Path,
    stop=None,
    progress=print,
    progress_factory=None,
    overwrite: bool = False,
    plots: bool = True,
    threads: int | None = None,
) -> CompareOutcome:
    """Fly ``scenario`` with each of ``controllers`` and write their runs, the ranking, the table and
    the figures.

    A controller is a registered name, a Python controller (an object with ``step``) or its text
    ``module:factory(...)`` (``sim.callback``); each run's folder is ``out_dir/<name>`` as
    ``io.outputs.folder_name`` writes it (``:`` as ``_``). ``out_dir`` holding another command's
    outputs is refused unless ``overwrite``. Interrupted, COMPARE.md is written for the runs done
    and says that it was. ``plots=False``: no overlay figures (COMPARE.md says so). ``threads``: runs
    flown at once (default: every core; ``vtolftc.studies.flights``), each the same to the bit as
    alone; a loop not compiled yet is compiled by the first run, flown alone; with a Python controller
    among them, one at a time."""
    flown: dict[str, tuple] = {}  # name -> (controller, the text that makes a Python one)
    for c in controllers:  # an unknown name or a controller that does not load is refused before anything is written
        if not isinstance(c, str):
            check_protocol(c)
            flown[controller_name(c)] = (c, None)
        elif is_import_path(c):
            text = python_spec.parse(c).text
            flown[text] = (load_controller(c, scenario), text)
        else:
            controller_spec(c)
            flown[c] = (c, None)
    if len(flown) != len(controllers):
        from ..errors import ConfigError

        raise ConfigError("--controllers", ",".join(map(str, controllers)), "each controller once")
    out = Path(out_dir)
    runs: dict[str, SimulationResult] = {}
    interrupted = False
    with OutputFolder(out, "--out", identity=writer("compare", scenario.name, flown), overwrite=overwrite):
        names = list(flown)
        label = [f"[{i}/{len(names)}]" for i in range(1, len(names) + 1)]

        def fly(i, bar):
            controller, text = flown[names[i]]
            return simulate(scenario, controller, stop=stop, progress=bar, controller_spec=text)

        def bar(i):
            return progress_factory(f"{label[i]} {names[i]}")

        # a Python controller is called back at every control step and needs the GIL each time: beside another
        # run it waits for it (measured: airframe-fault, rftc, se3, pid and the docs' PDGravity 5.1 s alone, 8.2 s
        # on two threads), so a compare with one flies one run at a time
        width = 1 if any(not isinstance(c, str) for c, _ in flown.values()) else threads
        done: dict[int, SimulationResult] = {}
        for i, r in fly_runs(len(names), fly, width, stop,
                             started=lambda i: progress(f"{label[i]} {scenario.name} with {names[i]} ..."),
                             bar=None if progress_factory is None else bar):  # fmt: skip
            r.save(out / folder_name(names[i]))
            done[i] = r
            progress(f"      {label[i]} {r.status.label} at t = {r.t_end:.4g} s"
                     + (f": {r.controller_error}" if r.controller_error else ""))  # fmt: skip
            interrupted = interrupted or r.status.label == "interrupted"
        runs = {names[i]: done[i] for i in sorted(done)}  # in the order asked, whichever ended first
        _write_compare(scenario, runs, list(flown), out, interrupted, plots)
    return CompareOutcome(runs, table(runs), interrupted)


def _write_compare(scenario: Scenario, runs: dict, asked: list[str], out: Path, interrupted: bool, draw: bool) -> None:
    """COMPARE.md and (``draw``) the overlay figures of the runs flown (all of ``asked``, or those done
    before a stop)."""
    rs = list(runs.values())
    if draw:
        plots.fig_error_comparison(rs, out, "position_error_and_torque")
        plots.fig_comparison(rs, out, "z_errors")
        if any(r.rotor_stage for r in rs):
            plots.fig_rotor_comparison(rs, out, "rotor_commands")
    stopped = ""
    if interrupted:
        missing = [k for k in asked if k not in runs]
        stopped = (f"**Interrupted**: {len(runs)} of {len(asked)} controllers flown, the last of them stopped "
                   f"before the horizon; not flown: {', '.join(missing) or 'none'}. Rerun the same command for "
                   "the whole comparison.\n\n")  # fmt: skip
    head = (
        f"# {scenario.name}: {', '.join(runs)}\n\n{scenario.description}\n\n" + stopped
        + "Every controller flew the same scenario; each run's own files are in its folder "
        "(metrics.json there: every metric at full precision, its unit and window in `about`).\n\n"
        + "## Who won\n\n" + ranking(runs) + "\n" + verdicts(runs) + "\n## Every metric\n\n"
    )  # fmt: skip
    figs = "\n![errors](position_error_and_torque.png)\n\n![z](z_errors.png)\n"
    if any(r.rotor_stage for r in rs):
        figs += "\n![rotors](rotor_commands.png)\n"
    if not draw:
        figs = "\n(No figures: compare --no-plots; `vtolftc plot DIR/CONTROLLER` draws a run's own.)\n"
    write_text(out / "COMPARE.md", head + table(runs) + figs)
