"""``vtolftc reproduce``: Section V of the paper, its figures, and a report of what was measured.

Runs scenario A with rftc, scenario B with rftc and the baseline (and scenario A once more
with the law's domain checks strict, to show where the literal law stops), writes Figs. 1-5,
each run's metrics and time series, the ``check`` output, and REPORT.md, which sets each of
the paper's claims beside the measured numbers.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..base.outputs import OutputFolder, write_text, writer
from ..base.windows import TAIL_S
from ..io import plots
from ..io.fmt import value as fmt_value  # noqa: F401 - 4 significant digits, no rounding noise
from ..scenario.config import load_scenario
from ..sim.result import SimulationResult
from ..sim.run import simulate
from . import conditions
from .flights import fly_runs

CONVERGED_POS = 0.05  # m: what "converged" means in the report
CONVERGED_YAW = 0.02  # rad


def _err_before(r: SimulationResult, t: float) -> tuple[float, float]:
    k = int(np.searchsorted(r.time, t - 1e-9)) - 1
    if k < 0 or r.time[k] < t - 1.0:
        return float("nan"), float("nan")
    return float(np.linalg.norm(r.pos_err[k])), float(abs(r.yaw_err[k]))


def _row(*cells) -> str:
    """A Markdown table row; a '|' inside a cell (as in |p - p_r|) is escaped."""
    return "| " + " | ".join(str(c).replace("|", "\\|") for c in cells) + " |"


# The practical presets' requirements (docs/practical.md): metric, test, shown bound.
PRACTICAL_REQUIREMENTS = (
    ("status", lambda v: v == "completed", "completed"),
    ("pos_err_rms_settled", lambda v: v is not None and v < 0.05, "< 0.05 m"),
    ("pos_err_peak_after_fault", lambda v: v is not None and v < 0.5, "< 0.5 m"),
    ("yaw_err_final", lambda v: v is not None and v < 0.02, "< 0.02 rad"),
    ("torque_max_abs_after_1s", lambda v: max(v) <= 5.0, "<= 5 N m each axis"),
    ("thrust_max_over_weight", lambda v: v is not None and v <= 4.0, "<= 4 m g"),
    ("torque_reversals_per_s", lambda v: None not in v and max(v) <= 10.0, "<= 10 per s each axis"),
)
BASELINE_WORSE = 5.0  # "clearly worse": the baseline's settled RMS error at least this many times larger


@dataclass(frozen=True)
class ReportRun:
    """One run of the report: its folder name, scenario, overrides, controller, and the status it
    is expected to end with (None: whatever it measures is the result, as for remark1-rotors)."""

    key: str
    scenario: str
    overrides: tuple[str, ...]
    controller: str
    expect: str | None = "completed"


REPORT_GIF_FRAMES = 100  # fig10's animation: a frame every 0.6 s of its 60 s (200 frames were half of reproduce's time)


def report_runs() -> list[ReportRun]:
    """Every run of the report."""
    strict = ("controller.on_barrier_left='stop'", "controller.on_ucz_nonpositive='stop'")
    return [
        ReportRun("paper-a_rftc", "paper-a", (), "rftc"),
        ReportRun("paper-b_rftc", "paper-b", (), "rftc"),
        ReportRun("paper-b_baseline", "paper-b", (), "baseline"),
        ReportRun("paper-a_rftc_strict", "paper-a", strict, "rftc", expect="barrier_left"),
        ReportRun("practical-a_rftc", "practical-a", (), "rftc"),
        ReportRun("practical-a_baseline", "practical-a", (), "baseline"),
        ReportRun("practical-b_rftc", "practical-b", (), "rftc"),
        ReportRun("practical-b_baseline", "practical-b", (), "baseline"),
        ReportRun("quad-rotor-fault_rftc", "quad-rotor-fault", (), "rftc"),
        ReportRun("quad-rotor-fault_baseline", "quad-rotor-fault", (), "baseline"),
        ReportRun("remark1-rotors_rftc", "remark1-rotors", (), "rftc", expect=None),
    ]


@dataclass(frozen=True)
class ReproduceOutcome:
    """What ``reproduce`` did: the report (None if interrupted first), whether it was
    interrupted, and each run that ended otherwise than expected ("key: expected X, got Y")."""

    report: Path | None
    interrupted: bool
    unexpected: tuple[str, ...]


def reproduce(
    out_dir: str | Path, progress=print, stop=None, progress_factory=None, overwrite: bool = False,
    threads: int | None = None,
) -> ReproduceOutcome:
    """Run Section V and the practical presets into ``out_dir`` and write REPORT.md there.

    ``out_dir`` is checked, locked and cleaned of a previous reproduce's files before the first
    run (``vtolftc.base.outputs.OutputFolder``; a folder with files vtolftc did not write is refused).
    ``stop`` (a callable) ends the runs flying as ``interrupted`` and starts no other: the runs
    done so far are kept, no REPORT.md is written. ``threads``: runs flown at once (default: every
    core this process may use; ``vtolftc.studies.flights``), each the same to the bit as alone; a
    loop not compiled yet is compiled by the first run, flown alone. ``progress_factory(label)`` may
    give a run flown alone a ``progress(t, t_final)`` callback.
    """
    out = Path(out_dir)
    with OutputFolder(out, "--out", identity=writer("reproduce"), overwrite=overwrite):
        return _reproduce(out, progress, stop, progress_factory, threads)


def _reproduce(out: Path, progress, stop, progress_factory, threads: int | None) -> ReproduceOutcome:
    jobs = report_runs()
    scns = [load_scenario(job.scenario, list(job.overrides)) for job in jobs]
    runs: dict[str, SimulationResult] = {}
    unexpected: dict[int, str] = {}
    label = [f"[{i}/{len(jobs)}]" for i in range(1, len(jobs) + 1)]

    def started(i):
        scn = scns[i]
        progress(f"{label[i]} {scn.name} with {jobs[i].controller}: {round(scn.sim.t_final / scn.sim.dt):,} steps ...")

    def fly(i, bar):
        t0 = time.perf_counter()
        return simulate(scns[i], controller=jobs[i].controller, stop=stop, progress=bar), time.perf_counter() - t0

    def bar(i):
        return progress_factory(f"{label[i]} {jobs[i].key}")

    interrupted = False
    for i, (r, seconds) in fly_runs(len(jobs), fly, threads, stop, started,
                                    bar=None if progress_factory is None else bar):  # fmt: skip
        job = jobs[i]
        r.save(out / job.key)
        runs[job.key] = r
        progress(f"      {label[i]} {r.status.label} at t = {r.t_end:.3f} s in {seconds:.1f} s")
        interrupted = interrupted or r.status.label == "interrupted"
        if job.expect is not None and r.status.label not in (job.expect, "interrupted"):
            unexpected[i] = f"{job.key}: expected {job.expect}, got {r.status.label} at t = {r.t_end:.4g} s"
            progress(f"      UNEXPECTED: {unexpected[i]}")
    if interrupted:
        progress(f"interrupted: {len(runs)} of {len(jobs)} runs written to {out}; REPORT.md not written")
        return ReproduceOutcome(None, True, tuple(unexpected[i] for i in sorted(unexpected)))
    unexpected = [unexpected[i] for i in sorted(unexpected)]

    progress("figures ...")
    ra, rb, rbb = runs["paper-a_rftc"], runs["paper-b_rftc"], runs["paper-b_baseline"]
    figs = out / "figures"
    plots.fig_trajectory(ra, figs)
    plots.fig_position_yaw(ra, figs)
    plots.fig_velocity_error(ra, figs)
    plots.fig_wrench(ra, figs)
    plots.fig_comparison([rb, rbb], figs)
    for x in ("a", "b"):
        trio = [runs[f"paper-{x}_rftc"], runs[f"practical-{x}_rftc"], runs[f"practical-{x}_baseline"]]
        plots.fig_error_comparison(trio, figs, f"fig6{x}_paper_practical_baseline")
    plots.fig_wrench(runs["practical-a_rftc"], figs, "fig7_practical_a_force_torque")
    plots.fig_rotors(runs["quad-rotor-fault_rftc"], figs, "fig8_quad_rotor_fault_rotors")
    from ..io.animate import render

    rq = runs["quad-rotor-fault_rftc"]
    series = {k: rq[k] for k in ("t", "p", "q", "p_r", "rotor_thrust")}
    render(rq.scenario, series, figs / "fig10_quad_rotor_fault.gif", max_frames=REPORT_GIF_FRAMES)
    plots.fig_error_comparison(
        [runs["quad-rotor-fault_rftc"], runs["quad-rotor-fault_baseline"]], figs, "fig9_quad_rotor_fault_errors"
    )

    names = ("paper-a", "paper-b", "practical-a", "practical-b", "quad-rotor-fault", "remark1-rotors")
    checks = {name: conditions.evaluate(load_scenario(name)) for name in names}
    write_text(out / "check.json", json.dumps({k: conditions.as_dicts(v) for k, v in checks.items()}, indent=2))
    write_text(out / "check.txt", "\n\n".join(f"{k}\n" + "\n".join(c.line() for c in v) for k, v in checks.items()))

    report = write_text(out / "REPORT.md", _report(runs, checks))
    progress(f"wrote {report}")
    for line in unexpected:
        progress(f"a run ended otherwise than the report expects: {line}")
    return ReproduceOutcome(report, False, tuple(unexpected))


def _metric_keys(ms: list[dict]) -> list[str]:
    keys: list[str] = []
    for m in ms:
        keys += [k for k in m if k not in keys and k not in ("scenario", "controller", "status_reason")]
    return keys


def _side_by_side(cols: dict[str, SimulationResult]) -> list[str]:
    ms = [r.metrics() for r in cols.values()]
    out = ["| metric | " + " | ".join(cols) + " |", "|---|" + "---|" * len(cols)]
    out += [_row(k, *(fmt_value(m.get(k)) for m in ms)) for k in _metric_keys(ms)]
    return out + [""]


def _ratio(worse: dict, better: dict) -> float:
    a, b = worse.get("pos_err_rms_settled"), better.get("pos_err_rms_settled")
    if a is None:  # the baseline stopped before the window: infinitely worse
        return float("inf")
    return a / b if b else float("nan")


def _practical_sections(runs: dict[str, SimulationResult]) -> list[str]:
    L = ["## The practical law (docs/practical.md)\n"]
    L.append(
        "The paper's structure (20)-(28) with each modification of docs/practical.md switched on, at a 1 kHz "
        "control rate, on the trajectories, disturbance (47) and fault event (48) of Section V. The baseline "
        "is the same law without its fault-tolerant terms (eps_bar = eps_bar_tau = rho_p = rho_a = 0).\n"
    )
    L.append("### Requirements of the practical presets\n")
    names = ("practical-a", "practical-b")
    ms = {n: runs[f"{n}_rftc"].metrics() for n in names}
    mb = {n: runs[f"{n}_baseline"].metrics() for n in names}
    L.append("| requirement | " + " | ".join(names) + " | met |")
    L.append("|---|---|---|---|")
    for key, test, shown in PRACTICAL_REQUIREMENTS:
        ok = all(ms[n][key] is not None and test(ms[n][key]) for n in names)
        L.append(_row(f"{key} {shown}", *(fmt_value(ms[n][key]) for n in names), "yes" if ok else "**NO**"))
    ratios = {n: _ratio(mb[n], ms[n]) for n in names}
    ok = all(r >= BASELINE_WORSE for r in ratios.values())
    L.append(
        _row(
            f"baseline clearly worse after the fault (RMS ratio >= {BASELINE_WORSE:g})",
            *(f"{fmt_value(ratios[n])} ({fmt_value(mb[n]['pos_err_rms_settled'])} m)" for n in names),
            "yes" if ok else "**NO**",
        )
    )
    L.append("")
    for x, label in (("a", "A (circle)"), ("b", "B (hover)")):
        L.append(f"### Scenario {label}: paper law, practical law, baseline\n")
        cols = {
            f"paper law (paper-{x}, {runs[f'paper-{x}_rftc'].scenario.sim.control_dt:g} s)": runs[f"paper-{x}_rftc"],
            f"practical law (practical-{x})": runs[f"practical-{x}_rftc"],
            f"baseline (practical-{x})": runs[f"practical-{x}_baseline"],
        }
        if x == "b":
            cols["baseline (paper-b)"] = runs["paper-b_baseline"]
        L += _side_by_side(cols)
        L.append(f"![paper, practical, baseline](figures/fig6{x}_paper_practical_baseline.png)\n")
    L.append("![practical-a: applied force and torque](figures/fig7_practical_a_force_torque.png)\n")

    rq, rqb = runs["quad-rotor-fault_rftc"], runs["quad-rotor-fault_baseline"]
    mq, mqb = rq.metrics(), rqb.metrics()
    L.append("### A real airframe: quad-rotor-fault\n")
    util = mq.get("rotor_utilisation_max_after_fault")
    L.append(
        f"Rotor limits [{fmt_value(mq.get('rotor_f_min'))}, {fmt_value(mq.get('rotor_f_max'))}] N, rotor lag "
        f"{rq.scenario.actuators.time_constant:g} s; rotor 1 loses 40 % with a bias at "
        f"{rq.scenario.faults.first_onset():g} s. Practical law: status {mq['status']}, settled RMS "
        f"{fmt_value(mq['pos_err_rms_settled'])} m (requirement < 0.1 m: "
        f"{'met' if mq['status'] == 'completed' and (mq['pos_err_rms_settled'] or 1) < 0.1 else '**NOT met**'}); "
        f"baseline {fmt_value(mqb['pos_err_rms_settled'])} m. Every rotor command stays inside its limits by "
        f"construction (the allocator); after the fault the largest command reached {fmt_value(util)} of f_max "
        f"(headroom {fmt_value(None if util is None else 1.0 - util)}), the allocator cut something in "
        f"{fmt_value(mq.get('rotor_saturation_fraction'))} of the control steps, and the largest unallocated "
        f"[T, tau_x, tau_y, tau_z] was {fmt_value(mq.get('unallocated_max_abs'))}.\n"
    )
    t, cmd = rq.time, rq["rotor_cmd"]
    onset = rq.scenario.faults.first_onset()
    f_max = mq.get("rotor_f_max") or float("nan")
    first = cmd[(t >= onset) & (t < onset + 1.0)]
    later = cmd[t >= onset + 1.0]
    if first.size and later.size:
        L.append(
            f"From the log (every {rq.scenario.sim.log_dt:g} s): the largest rotor command was "
            f"{fmt_value(float(first.max()) / f_max)} of f_max in the first second after the onset and "
            f"{fmt_value(float(later.max()) / f_max)} of f_max afterwards.\n"
        )
    L += _side_by_side({"practical law": rq, "baseline": rqb})
    L.append("![quad-rotor-fault: rotor thrusts](figures/fig8_quad_rotor_fault_rotors.png)\n")
    L.append("![quad-rotor-fault: errors](figures/fig9_quad_rotor_fault_errors.png)\n")
    L.append("![quad-rotor-fault: the vehicle, its rotors (rotor 1 red from its fault) and their thrust]"
             "(figures/fig10_quad_rotor_fault.gif)\n")  # fmt: skip

    rr = runs["remark1-rotors_rftc"]
    mr = rr.metrics()
    ma_tau = runs["paper-a_rftc"].metrics()["torque_max_abs_after_1s"]
    d_arm = rr.scenario.vehicle.arm
    L.append("### Remark 1: rotors 1 and 3 faulted, the paper's law\n")
    L.append(
        f"remark1-rotors puts the faults on rotors 1 and 3 through the exact inverse of (12) (no limits), as "
        f"Remark 1 reads, and flies the paper's law: status `{mr['status']}` at t = {rr.t_end:.4g} s "
        f"({rr.status.reason}). "
        + (
            f"Before the onset the law already demands |tau_n| up to {fmt_value(ma_tau)} N m (after 1 s, paper-a); "
            f"through the inverse of (12) that is rotor thrusts of order |tau_n| / D and |tau_n| / (4 C), i.e. "
            f"{fmt_value(max(ma_tau) / (2 * d_arm))} N, and a loss of efficiency of rotors 1 and 3 turns a share of "
            f"them into thrust and torque errors of that order at the onset. The fault model of Remark 1 is "
            f"sound; it is the size of this law's demands that makes it fatal."
            if rr.status.label != "completed"
            else "It completed."
        )
        + "\n"
    )
    return L


SINK_DEPTH = 1.0  # m: the z error is "sinking" below this
SINK_KEEP = 0.9  # a sinking that keeps at least this share of its rate from one 5 s window to the next


def _sinking(r: SimulationResult) -> tuple[str, str]:
    """Verdict on "the z error diverges to -inf" from the last 10 s of a run, and the numbers behind it.

    A finite run cannot show a limit at -inf. What it can show: the error is below -SINK_DEPTH
    and still falling, and its rate over the last 5 s keeps at least SINK_KEEP of the rate over
    the 5 s before (no sign of settling): "yes, as far as a finite run shows". Falling but
    slowing down: "partly" (it may settle at a finite offset). Otherwise "NO".
    """
    t, z = r.time, r.pos_err[:, 2]
    t1 = r.t_end

    def z_at(tq):
        return float(np.interp(tq, t, z))

    if t1 - t[0] < 10.0:
        return "not shown", f"the run is shorter than the 10 s the verdict reads (t_end = {t1:.4g} s)"
    rate_prev = (z_at(t1 - 5.0) - z_at(t1 - 10.0)) / 5.0
    rate_last = (z_at(t1) - z_at(t1 - 5.0)) / 5.0
    numbers = (
        f"final p_e,z = {z[-1]:.4g} m; mean rate of p_e,z over the last 5 s {rate_last:.3g} m/s, over the 5 s "
        f"before {rate_prev:.3g} m/s (yes: below -{SINK_DEPTH:g} m and the rate keeps >= {SINK_KEEP:g} of itself; "
        f"partly: below and falling, but slowing)"
    )
    sinking = z[-1] < -SINK_DEPTH and rate_last < 0.0
    if not sinking:
        return "NO", numbers
    if rate_prev < 0.0 and rate_last <= SINK_KEEP * rate_prev:
        return "yes (as far as a finite run shows)", numbers
    return "partly (sinks, but slowing: it may settle at a finite offset)", numbers


def _report(runs: dict[str, SimulationResult], checks) -> str:
    L = []
    L.append("# Section V of the paper, reproduced\n")
    L.append(
        "Generated by `vtolftc reproduce`. Every number below was measured in this run; the paper's claims "
        "are set beside them, and where they disagree this report says so.\n"
    )
    L += _claims_section(runs)
    L += _domain_section(runs)
    L += _practical_sections(runs)
    L += _conditions_section(checks)
    L.append("## Metrics of every run\n")
    L += _side_by_side(runs)
    L += _figures_section()
    return "\n".join(L) + "\n"


def _claims_section(runs: dict[str, SimulationResult]) -> list[str]:
    """The paper's claims of Section V, each against what this run measured."""
    ra, rb, rbb, rs = runs["paper-a_rftc"], runs["paper-b_rftc"], runs["paper-b_baseline"], runs["paper-a_rftc_strict"]
    ma, mb, mbb, ms = (r.metrics() for r in (ra, rb, rbb, rs))
    onset = ra.scenario.faults.onset
    ea, ya = _err_before(ra, onset)
    eb, _ = _err_before(rb, onset)
    L = []
    L.append("## The paper's claims against this run\n")
    L.append("| claim (Section V) | measured | agrees |")
    L.append("|---|---|---|")
    conv_a = ra.t_end >= onset and ea < CONVERGED_POS and ya < CONVERGED_YAW
    L.append(
        _row(
            f"A: position and yaw converge before the fault at {onset:g} s",
            f"|p - p_r| = {fmt_value(ea)} m, |psi - psi_r| = {fmt_value(ya)} rad just before {onset:g} s "
            f"(yes: below {CONVERGED_POS:g} m and {CONVERGED_YAW:g} rad)",
            "yes" if conv_a else "NO",
        )
    )
    rec_a = ma["status"] == "completed" and ma["pos_err_final"] < CONVERGED_POS and ma["yaw_err_final"] < CONVERGED_YAW
    L.append(
        _row(
            "A: converges again after the fault",
            f"status {ma['status']}; final |p - p_r| = {fmt_value(ma['pos_err_final'])} m, "
            f"|psi - psi_r| = {fmt_value(ma['yaw_err_final'])} rad; RMS over [{onset + ma['settle_time']:g} s, end] = "
            f"{fmt_value(ma['pos_err_rms_settled'])} m (yes: completed, final errors below {CONVERGED_POS:g} m and "
            f"{CONVERGED_YAW:g} rad)",
            "yes" if rec_a else "NO",
        )
    )
    rec_b = mb["status"] == "completed" and mb["pos_err_final"] < CONVERGED_POS
    L.append(
        _row(
            "B: rftc errors converge to zero despite the fault",
            f"status {mb['status']}; final |p - p_r| = {fmt_value(mb['pos_err_final'])} m (before the fault {fmt_value(eb)} m; "
            f"yes: completed, final error below {CONVERGED_POS:g} m)",
            "yes" if rec_b else "NO",
        )
    )
    verdict, numbers = _sinking(rbb)
    L.append(
        _row(
            "B: the baseline's z errors diverge to negative infinity",
            f"status {mbb['status']} at {rbb.t_end:.2f} s; {numbers}",
            verdict,
        )
    )
    small = max(ma["torque_max_abs_after_1s"]) < 10.0 and max(ma["torque_reversals_per_s"]) < 10.0
    L.append(
        _row(
            "A: the applied force and torque are bounded; the oscillation is of small amplitude, tolerable in real "
            "maneuvers",
            f"thrust up to {fmt_value(ma['thrust_max'])} N ({fmt_value(ma['thrust_max_over_weight'])} m g); |tau_n| up to "
            f"{fmt_value(ma['torque_max_abs'])} N m, after 1 s {fmt_value(ma['torque_max_abs_after_1s'])} N m; torque sign "
            f"changes {fmt_value(ma['torque_reversals_per_s'])} per s over the last {TAIL_S:g} s (yes: |tau_n| after 1 s below "
            f"10 N m and fewer than 10 sign changes per s on every axis)",
            "yes" if small else "NO",
        )
    )
    L.append("")
    return L


def _domain_section(runs: dict[str, SimulationResult]) -> list[str]:
    """Where the paper's own parameters leave its law's domain, measured."""
    ra, rb, rbb, rs = runs["paper-a_rftc"], runs["paper-b_rftc"], runs["paper-b_baseline"], runs["paper-a_rftc_strict"]
    ma, mb, mbb, ms = (r.metrics() for r in (ra, rb, rbb, rs))
    L = []
    L.append("## Where the paper's own numbers leave its law's domain\n")
    L.append(
        f"- The initial pitch condition (29) fails in scenario A: see the check below. With the law's domain checks "
        f'strict (`controller.on_barrier_left = "stop"`), scenario A stops at t = {rs.t_end:.4g} s with status '
        f"`{ms['status']}` ({rs.status.reason}). The preset therefore goes on through it with "
        f'`on_barrier_left = "saturate"` (Gamma_1 held at |theta_e| = 0.99 k_theta): in scenario A the barrier was '
        f"left during {ma['barrier_left_steps']} control steps, the first at t = {fmt_value(ma['barrier_left_first_t'])} s."
    )
    L.append(
        f"- u_c,z <= 0 (where (21) is meaningless) occurred in {ma['u_cz_nonpositive_steps']} control steps of A, "
        f"{mb['u_cz_nonpositive_steps']} of B; min u_c,z: A {fmt_value(ma['u_cz_min'])}, B {fmt_value(mb['u_cz_min'])} m/s^2."
    )
    L.append(
        f"- The paper gives no step size. The law only runs at a control period of about 1e-5 s with finite-difference "
        f"derivatives of the attitude command: the presets use sim.dt = sim.control_dt = "
        f"{ra.scenario.sim.control_dt:g} s. The check's discrete-time limit for the attitude loop and the measured "
        f"runs are in docs/design.md."
    )
    L.append("")
    return L


def _conditions_section(checks) -> list[str]:
    """The conditions of ``vtolftc check`` for each scenario, as tables."""
    L = []
    L.append("## Conditions (`vtolftc check`)\n")
    for name, conds in checks.items():
        L.append(f"### {name}\n")
        L.append("| condition | holds | numbers | meaning |")
        L.append("|---|---|---|---|")
        for c in conds:
            verdict = {True: "yes", False: "**NO**", None: "n/a"}[c.holds]
            L.append(_row(c.name, verdict, c.numbers, c.meaning))
        L.append("")
    return L


def _figures_section() -> list[str]:
    L = []
    L.append("## Figures\n")
    for stem, cap in (
        ("fig1_trajectory", "Fig. 1: scenario A, 3-D trajectory"),
        ("fig2_position_yaw", "Fig. 2: scenario A, position and yaw"),
        ("fig3_velocity_error", "Fig. 3: scenario A, velocity errors"),
        ("fig4_force_torque", "Fig. 4: scenario A, applied force and torque"),
        ("fig5_z_comparison", "Fig. 5: scenario B, z errors of rftc and the baseline"),
    ):
        L.append(f"![{cap}](figures/{stem}.png)\n")
    return L
