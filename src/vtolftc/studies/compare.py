"""``vtolftc compare``: one scenario flown by several controllers, side by side.

Every controller flies the same scenario (same vehicle, faults, disturbance, reference). Each
run keeps its own outputs in ``DIR/<controller>/``; ``DIR/COMPARE.md`` holds one table of the
metrics side by side and the overlay figures (position error, demanded torque, rotor commands).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..control.registry import spec as controller_spec
from ..io import plots
from ..io.fmt import value as fmt_value
from ..io.outputs import OutputFolder, folder_name, write_text
from ..scenario.config import Scenario
from ..sim.callback import check_protocol, controller_name, is_import_path, load_controller
from ..sim.metric_defs import METRICS, window_text
from ..sim.result import SimulationResult
from ..sim.run import simulate

TABLE_KEYS = (
    "status",
    "recovered",
    "t_end",
    "pos_err_rms_settled",
    "pos_err_peak_after_fault",
    "pos_err_final",
    "yaw_err_final",
    "thrust_max_over_weight",
    "torque_max_abs_after_1s",
    "torque_reversals_per_s",
    "rotor_utilisation_max_after_fault",
    "rotor_saturation_fraction",
    "rotor_saturation_fraction_after_1s",
    "unallocated_max_abs",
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
    scn = next(iter(runs.values())).scenario
    onset, settle = scn.faults.first_onset(), scn.metrics.settle_time
    lines = ["| metric | unit | window | " + " | ".join(ms) + " |", "|---|---|---|" + "---|" * len(ms)]
    for key in TABLE_KEYS:
        if any(key in m for m in ms.values()):
            d = METRICS[key]
            lines.append(f"| {key} | {d.unit} | {window_text(d.window, onset, settle)} | "
                         + " | ".join(fmt_value(m.get(key)) for m in ms.values()) + " |")  # fmt: skip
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


def compare(
    scenario: Scenario, controllers: list[str], out_dir: str | Path, stop=None, progress=print, progress_factory=None
) -> CompareOutcome:
    """Fly ``scenario`` with each of ``controllers`` and write their runs, the table and the figures.

    A controller is a registered name, a Python controller (an object with ``step``) or its
    ``module:factory`` (``sim.callback``);
    each run's folder is ``out_dir/<name>`` as ``io.outputs.folder_name`` writes it (``:`` as ``_``)."""
    flown: dict[str, object] = {}
    for c in controllers:  # an unknown name or a controller that does not load is refused before anything is written
        if not isinstance(c, str):
            check_protocol(c)
            flown[controller_name(c)] = c
        elif is_import_path(c):
            flown[c] = load_controller(c, scenario)
        else:
            controller_spec(c)
            flown[c] = c
    if len(flown) != len(controllers):
        from ..errors import ConfigError

        raise ConfigError("--controllers", ",".join(map(str, controllers)), "each controller once")
    out = Path(out_dir)
    runs: dict[str, SimulationResult] = {}
    with OutputFolder(out, "--out"):
        for i, name in enumerate(flown, 1):
            progress(f"[{i}/{len(flown)}] {scenario.name} with {name} ...")
            bar = progress_factory(f"[{i}/{len(flown)}] {name}") if progress_factory else None
            try:
                r = simulate(scenario, flown[name], stop=stop, progress=bar)
            finally:
                if bar is not None:
                    bar.done()
            r.save(out / folder_name(name))
            runs[name] = r
            progress(f"      {r.status.label} at t = {r.t_end:.4g} s"
                     + (f": {r.controller_error}" if r.controller_error else ""))  # fmt: skip
            if r.status.label == "interrupted":
                return CompareOutcome(runs, table(runs), True)
        rs = list(runs.values())
        plots.fig_error_comparison(rs, out, "position_error_and_torque")
        plots.fig_comparison(rs, out, "z_errors")
        if any(r.rotor_stage for r in rs):
            plots.fig_rotor_comparison(rs, out, "rotor_commands")
        text = table(runs)
        head = (
            f"# {scenario.name}: {', '.join(flown)}\n\n{scenario.description}\n\n"
            "Every controller flew the same scenario; each run's own files are in its folder "
            "(metrics.json there: every metric at full precision, its unit and window in `about`).\n\n"
            + verdicts(runs)
            + "\n"
        )
        figs = "\n![errors](position_error_and_torque.png)\n\n![z](z_errors.png)\n"
        if any(r.rotor_stage for r in rs):
            figs += "\n![rotors](rotor_commands.png)\n"
        write_text(out / "COMPARE.md", head + text + figs)
    return CompareOutcome(runs, text, False)
