"""``vtolftc report RUN_DIR``: a one-page REPORT.md for a saved run (``vtolftc run``).

It reads what the run wrote (metrics.json, scenario.toml, its figures) and adds: the status and why,
the figures of merit, the paper's conditions evaluated for the scenario as flown (``vtolftc check``),
the values sized from the airframe when there are any, and the figures. Nothing of the run is
changed; REPORT.md joins the folder's manifest.
"""

from __future__ import annotations

import json
from pathlib import Path

from ..errors import OutputError
from ..io.outputs import OutputFolder, write_text

SHOWN = (
    "pos_err_final", "yaw_err_final", "pos_err_rms_after_fault", "pos_err_peak_after_fault", "thrust_max_over_weight",
    "torque_max_abs_after_1s", "torque_increment_rms_after_1s", "torque_reversals_per_s", "u_cz_min",
    "barrier_left_steps", "theta_abs_max", "rotor_saturation_fraction", "rotor_utilisation_max_after_fault",
    "steps", "wall_time_s", "steps_per_s",
)  # fmt: skip


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, list):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    return "-" if v is None else str(v)


def report(run_dir: str | Path) -> Path:
    """Write ``run_dir/REPORT.md``; OutputError if ``run_dir`` holds no saved run."""
    from ..scenario.config import load_scenario
    from ..sim.result import ExitStatus
    from . import conditions

    d = Path(run_dir)
    metrics_path, scn_path = d / "metrics.json", d / "scenario.toml"
    if not d.is_dir() or not metrics_path.is_file() or not scn_path.is_file():
        raise OutputError(f"'{d}': not a run folder (it needs the metrics.json and scenario.toml of `vtolftc run`)")
    try:
        m = json.loads(metrics_path.read_text())
    except ValueError as exc:
        raise OutputError(f"'{metrics_path}': not readable JSON ({exc})") from None
    scn = load_scenario(scn_path)
    reason = next((s.reason for s in ExitStatus if s.label == m.get("status")), "")
    L = [f"# {m.get('scenario', scn.name)} flown by {m.get('controller')}\n"]
    if scn.description:
        L.append(f"{scn.description}\n")
    L.append(
        f"**Status: {m.get('status')}** at t = {_fmt(m.get('t_end'))} s of {_fmt(m.get('t_final'))} s: {reason}.\n"
    )
    L.append(f"dt = {_fmt(m.get('dt'))} s, control_dt = {_fmt(m.get('control_dt'))} s, actuators "
             f"{m.get('actuators')}, sensors {scn.sensors.model}, fault onset {_fmt(m.get('fault_onset'))} s.\n")  # fmt: skip
    L.append("| metric | value |\n|---|---|")
    L += [f"| {k} | {_fmt(m[k])} |" for k in SHOWN if k in m]
    L.append("\n## The paper's conditions for this scenario\n")
    for c in conditions.evaluate(scn):
        verdict = {True: "holds", False: "**fails**", None: "n/a"}[c.holds]
        L.append(f"- {c.name}: {verdict}. {c.numbers}. {c.meaning}")
    figs = sorted(p.name for p in d.glob("*.png"))
    L.append("\n## Figures\n")
    L += [f"![{Path(f).stem}]({f})" for f in figs] or ["(none: the run was made with --no-plots or was interrupted)"]
    out = d / "REPORT.md"
    with OutputFolder(d, "RUN_DIR", clean=False):
        write_text(out, "\n".join(L) + "\n")
    return out
