"""``vtolftc report RUN_DIR``: a one-page REPORT.md for a saved run (``vtolftc run``).

It reads what the run wrote (metrics.json, scenario.toml, its figures) and adds: the status and why,
the figures of merit, the paper's conditions evaluated for the scenario as flown (``vtolftc check``),
the values sized from the airframe when there are any, and the figures. Nothing of the run is
changed; REPORT.md joins the folder's manifest.
"""

from __future__ import annotations

import json
from pathlib import Path

from ..base.outputs import OutputFolder, write_text
from ..errors import OutputError
from ..io.fmt import value as fmt_value
from ..sim.metric_defs import NOT_DEFINED

SHOWN = (
    "recovered", "pos_err_final", "yaw_err_final", "pos_err_rms_settled", "pos_err_peak_after_fault", "thrust_max_over_weight",
    "torque_max_abs_after_1s", "torque_increment_rms_after_1s", "torque_reversals_per_s", "u_cz_min",
    "barrier_left_steps", "theta_abs_max", "rotor_saturation_fraction", "rotor_utilisation_max_after_fault",
    "unallocated_max_abs_after_fault", "steps", "wall_time_s", "steps_per_s",
)  # fmt: skip


def report(run_dir: str | Path) -> Path:
    """Write ``run_dir/REPORT.md``; OutputError if ``run_dir`` holds no saved run."""
    from ..scenario.config import load_scenario
    from ..sim.result import ExitStatus

    d = Path(run_dir)
    metrics_path, scn_path = d / "metrics.json", d / "scenario.toml"
    if d.is_dir() and (d / "campaign.json").is_file():
        raise OutputError(f"'{d}': a campaign folder, not a run folder: `vtolftc campaign report {d}` writes its REPORT.md")
    if d.is_dir() and (d / "COMPARE.md").is_file():
        raise OutputError(f"'{d}': a compare folder (its COMPARE.md is its report); `vtolftc report {d}/CONTROLLER` "
                          "reports one of its runs")  # fmt: skip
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
        f"**Status: {m.get('status')}** at t = {fmt_value(m.get('t_end'))} s of {fmt_value(m.get('t_final'))} s: {reason}.\n"
    )
    L.append(f"dt = {fmt_value(m.get('dt'))} s, control_dt = {fmt_value(m.get('control_dt'))} s, actuators "
             f"{m.get('actuators')}, sensors {scn.sensors.model}, fault onset {fmt_value(m.get('fault_onset'))} s.\n")  # fmt: skip
    about = m.get("about", {})
    L.append("| metric | value | window |\n|---|---|---|")
    L += [f"| {k} | {_shown(m[k], about.get(k, {}))} | {_window(about.get(k))} |" for k in SHOWN if k in m]
    L += _conditions_section(scn, str(m.get("controller", "rftc")))
    figs = sorted(p.name for p in d.glob("*.png"))
    L.append("\n## Figures\n")
    L += [f"![{Path(f).stem}]({f})" for f in figs] or [_why_no_figures(d, m)]
    out = d / "REPORT.md"
    with OutputFolder(d, "RUN_DIR", clean=False):
        write_text(out, "\n".join(L) + "\n")
    return out


def _shown(v, about: dict) -> str:
    """A metric's value for the report, or what it is not: not defined for the law that flew."""
    if v is None and str(about.get("meaning", "")).startswith(NOT_DEFINED):
        return NOT_DEFINED
    return fmt_value(v, about.get("unit"))


def _window(about: dict | None) -> str:
    if not about or about.get("window") in (None, "-"):
        return "-"
    w = about.get("window_s")
    return about["window"] + (f" = [{fmt_value(w[0])}, {fmt_value(w[1])}] s" if w else "")


def _conditions_section(scn, controller: str) -> list[str]:
    """The paper's conditions when the run flew the paper's law (or its variant); else what the
    flown law itself checks."""
    from ..control.registry import CONTROLLERS, law
    from . import conditions

    own = law(controller) if controller in CONTROLLERS else None
    if own is None or own.name != "rftc":
        what = f"the law {controller}" + (f" ({own.description})" if own is not None else "")
        checks = "its own cross-key checks held (the run was allowed)" if own is not None and own.check else (
            "it declares no conditions of its own")  # fmt: skip
        return ["\n## Conditions\n",
                f"The paper's conditions (Assumptions 1-2, (24)-(25), (29)) are those of its law, rftc; this run flew "
                f"{what}: {checks}. `vtolftc check` evaluates the paper's conditions for rftc on this scenario.\n"]  # fmt: skip
    out = [f"\n## The paper's conditions for this scenario ({controller})\n"]
    for c in conditions.evaluate(scn):
        verdict = {True: "holds", False: "**fails**", None: "n/a"}[c.holds]
        note = f" ({conditions.SUFFICIENT})" if c.sufficient and c.holds is False else ""
        out.append(f"- {c.name}: {verdict}. {c.numbers}. {c.meaning}{note}")
    return out


def _why_no_figures(d: Path, m: dict) -> str:
    """Why a run folder holds no figure, as far as the folder tells."""
    if m.get("status") == "interrupted":
        return "(none: the run was interrupted, and an interrupted run is written at once, without figures)"
    if (d.parent / "COMPARE.md").is_file():
        return ("(none in this folder: it is one run of `vtolftc compare`, whose figures of every controller "
                "are in the folder above, with COMPARE.md)")  # fmt: skip
    if (d / "animation.gif").is_file() or (d / "animation.mp4").is_file():
        return "(no still figures: the run was made with --no-plots; its animation is in this folder)"
    return "(none: the run was made with --no-plots, or saved by the Python API's save(), which draws none)"
