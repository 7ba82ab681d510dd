"""``vtolftc reproduce``: Section V of the paper, its figures, and a report of what was measured.

Runs scenario A with rftc, scenario B with rftc and the baseline (and scenario A once more
with the law's domain checks strict, to show where the literal law stops), writes Figs. 1-5,
each run's metrics and time series, the ``check`` output, and REPORT.md, which sets each of
the paper's claims beside the measured numbers.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from . import conditions, plots
from .config import load_scenario
from .result import SimulationResult
from .simulate import simulate

CONVERGED_POS = 0.05  # m: what "converged" means in the report
CONVERGED_YAW = 0.02  # rad


def _err_before(r: SimulationResult, t: float) -> tuple[float, float]:
    k = int(np.searchsorted(r.time, t - 1e-9)) - 1
    if k < 0 or r.time[k] < t - 1.0:
        return float("nan"), float("nan")
    return float(np.linalg.norm(r.pos_err[k])), float(abs(r.yaw_err[k]))


def _fmt(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, list):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def _row(*cells) -> str:
    """A Markdown table row; a '|' inside a cell (as in |p - p_r|) is escaped."""
    return "| " + " | ".join(str(c).replace("|", "\\|") for c in cells) + " |"


# The practical presets' requirements (docs/practical.md): metric, test, shown bound.
PRACTICAL_REQUIREMENTS = (
    ("status", lambda v: v == "completed", "completed"),
    ("pos_err_rms_after_fault", lambda v: v is not None and v < 0.05, "< 0.05 m"),
    ("pos_err_peak_after_fault", lambda v: v is not None and v < 0.5, "< 0.5 m"),
    ("yaw_err_final", lambda v: v is not None and v < 0.02, "< 0.02 rad"),
    ("torque_max_abs_after_1s", lambda v: max(v) <= 5.0, "<= 5 N m each axis"),
    ("thrust_max_over_weight", lambda v: v is not None and v <= 4.0, "<= 4 m g"),
    ("torque_reversals_per_s", lambda v: None not in v and max(v) <= 10.0, "<= 10 per s each axis"),
)
BASELINE_WORSE = 5.0  # "clearly worse": the baseline's after-fault RMS error at least this many times larger


def report_runs() -> list[tuple[str, str, list[str], str]]:
    """(key, scenario, overrides, controller) of every run of the report."""
    strict = ["controller.on_barrier_left='stop'", "controller.on_ucz_nonpositive='stop'"]
    return [
        ("paper-a_rftc", "paper-a", [], "rftc"),
        ("paper-b_rftc", "paper-b", [], "rftc"),
        ("paper-b_baseline", "paper-b", [], "baseline"),
        ("paper-a_rftc_strict", "paper-a", strict, "rftc"),
        ("practical-a_rftc", "practical-a", [], "rftc"),
        ("practical-a_baseline", "practical-a", [], "baseline"),
        ("practical-b_rftc", "practical-b", [], "rftc"),
        ("practical-b_baseline", "practical-b", [], "baseline"),
        ("quad-rotor-fault_rftc", "quad-rotor-fault", [], "rftc"),
        ("quad-rotor-fault_baseline", "quad-rotor-fault", [], "baseline"),
        ("remark1-rotors_rftc", "remark1-rotors", [], "rftc"),
    ]


def reproduce(out_dir: str | Path, progress=print) -> Path:
    """Run Section V and the practical presets into ``out_dir``; returns the path of REPORT.md."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    jobs = report_runs()
    runs: dict[str, SimulationResult] = {}
    for i, (key, name, sets, ctrl) in enumerate(jobs, 1):
        scn = load_scenario(name, sets)
        t0 = time.perf_counter()
        progress(f"[{i}/{len(jobs)}] {scn.name} with {ctrl}: {round(scn.sim.t_final / scn.sim.dt):,} steps ...")
        r = simulate(scn, controller=ctrl)
        r.save(out / key)
        runs[key] = r
        progress(f"      {r.status.label} at t = {r.t_end:.3f} s in {time.perf_counter() - t0:.1f} s")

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
    plots.fig_error_comparison(
        [runs["quad-rotor-fault_rftc"], runs["quad-rotor-fault_baseline"]], figs, "fig9_quad_rotor_fault_errors"
    )

    names = ("paper-a", "paper-b", "practical-a", "practical-b", "quad-rotor-fault", "remark1-rotors")
    checks = {name: conditions.evaluate(load_scenario(name)) for name in names}
    (out / "check.json").write_text(json.dumps({k: conditions.as_dicts(v) for k, v in checks.items()}, indent=2))
    (out / "check.txt").write_text("\n\n".join(f"{k}\n" + "\n".join(c.line() for c in v) for k, v in checks.items()))

    report = out / "REPORT.md"
    report.write_text(_report(runs, checks))
    progress(f"wrote {report}")
    return report


def _metric_keys(ms: list[dict]) -> list[str]:
    keys: list[str] = []
    for m in ms:
        keys += [k for k in m if k not in keys and k not in ("scenario", "controller", "status_reason")]
    return keys


def _side_by_side(cols: dict[str, SimulationResult]) -> list[str]:
    ms = [r.metrics() for r in cols.values()]
    out = ["| metric | " + " | ".join(cols) + " |", "|---|" + "---|" * len(cols)]
    out += [_row(k, *(_fmt(m.get(k)) for m in ms)) for k in _metric_keys(ms)]
    return out + [""]


def _ratio(worse: dict, better: dict) -> float:
    a, b = worse.get("pos_err_rms_after_fault"), better.get("pos_err_rms_after_fault")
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
        L.append(_row(f"{key} {shown}", *(_fmt(ms[n][key]) for n in names), "yes" if ok else "**NO**"))
    ratios = {n: _ratio(mb[n], ms[n]) for n in names}
    ok = all(r >= BASELINE_WORSE for r in ratios.values())
    L.append(
        _row(
            f"baseline clearly worse after the fault (RMS ratio >= {BASELINE_WORSE:g})",
            *(f"{_fmt(ratios[n])} ({_fmt(mb[n]['pos_err_rms_after_fault'])} m)" for n in names),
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
        f"Rotor limits [{_fmt(mq.get('rotor_f_min'))}, {_fmt(mq.get('rotor_f_max'))}] N, rotor lag "
        f"{rq.scenario.actuators.time_constant:g} s; rotor 1 loses 40 % with a bias at "
        f"{rq.scenario.faults.first_onset():g} s. Practical law: status {mq['status']}, after-fault RMS "
        f"{_fmt(mq['pos_err_rms_after_fault'])} m (requirement < 0.1 m: "
        f"{'met' if mq['status'] == 'completed' and (mq['pos_err_rms_after_fault'] or 1) < 0.1 else '**NOT met**'}); "
        f"baseline {_fmt(mqb['pos_err_rms_after_fault'])} m. Every rotor command stays inside its limits by "
        f"construction (the allocator); after the fault the largest command reached {_fmt(util)} of f_max "
        f"(headroom {_fmt(None if util is None else 1.0 - util)}), the allocator cut something in "
        f"{_fmt(mq.get('rotor_saturation_fraction'))} of the control steps, and the largest unallocated "
        f"[T, tau_x, tau_y, tau_z] was {_fmt(mq.get('unallocated_max_abs'))}.\n"
    )
    t, cmd = rq.time, rq["rotor_cmd"]
    onset = rq.scenario.faults.first_onset()
    f_max = mq.get("rotor_f_max") or float("nan")
    first = cmd[(t >= onset) & (t < onset + 1.0)]
    later = cmd[t >= onset + 1.0]
    if first.size and later.size:
        L.append(
            f"From the log (every {rq.scenario.sim.log_dt:g} s): the largest rotor command was "
            f"{_fmt(float(first.max()) / f_max)} of f_max in the first second after the onset and "
            f"{_fmt(float(later.max()) / f_max)} of f_max afterwards.\n"
        )
    L += _side_by_side({"practical law": rq, "baseline": rqb})
    L.append("![quad-rotor-fault: rotor thrusts](figures/fig8_quad_rotor_fault_rotors.png)\n")
    L.append("![quad-rotor-fault: errors](figures/fig9_quad_rotor_fault_errors.png)\n")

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
            f"Before the onset the law already demands |tau_n| up to {_fmt(ma_tau)} N m (after 1 s, paper-a); "
            f"through the inverse of (12) that is rotor thrusts of order |tau_n| / D and |tau_n| / (4 C), i.e. "
            f"{_fmt(max(ma_tau) / (2 * d_arm))} N, and a loss of efficiency of rotors 1 and 3 turns a share of "
            f"them into thrust and torque errors of that order at the onset. The fault model of Remark 1 is "
            f"sound; it is the size of this law's demands that makes it fatal."
            if rr.status.label != "completed"
            else "It completed."
        )
        + "\n"
    )
    return L


def _report(runs: dict[str, SimulationResult], checks) -> str:
    ra, rb, rbb, rs = runs["paper-a_rftc"], runs["paper-b_rftc"], runs["paper-b_baseline"], runs["paper-a_rftc_strict"]
    ma, mb, mbb, ms = (r.metrics() for r in (ra, rb, rbb, rs))
    onset = ra.scenario.faults.onset
    ea, ya = _err_before(ra, onset)
    eb, _ = _err_before(rb, onset)
    L = []
    L.append("# Section V of the paper, reproduced\n")
    L.append(
        "Generated by `vtolftc reproduce`. Every number below was measured in this run; the paper's claims "
        "are set beside them, and where they disagree this report says so.\n"
    )
    L.append("## The paper's claims against this run\n")
    L.append("| claim (Section V) | measured | agrees |")
    L.append("|---|---|---|")
    conv_a = ra.t_end >= onset and ea < CONVERGED_POS and ya < CONVERGED_YAW
    L.append(
        _row(
            f"A: position and yaw converge before the fault at {onset:g} s",
            f"|p - p_r| = {_fmt(ea)} m, |psi - psi_r| = {_fmt(ya)} rad just before {onset:g} s",
            "yes" if conv_a else "NO",
        )
    )
    rec_a = ma["status"] == "completed" and ma["pos_err_final"] < CONVERGED_POS and ma["yaw_err_final"] < CONVERGED_YAW
    L.append(
        _row(
            "A: converges again after the fault",
            f"status {ma['status']}; final |p - p_r| = {_fmt(ma['pos_err_final'])} m, "
            f"|psi - psi_r| = {_fmt(ma['yaw_err_final'])} rad; RMS over [{onset + 10:g} s, end] = "
            f"{_fmt(ma['pos_err_rms_after_fault'])} m",
            "yes" if rec_a else "NO",
        )
    )
    rec_b = mb["status"] == "completed" and mb["pos_err_final"] < CONVERGED_POS
    L.append(
        _row(
            "B: rftc errors converge to zero despite the fault",
            f"status {mb['status']}; final |p - p_r| = {_fmt(mb['pos_err_final'])} m (before the fault {_fmt(eb)} m)",
            "yes" if rec_b else "NO",
        )
    )
    z_end = rbb.pos_err[-1, 2]
    vz_end = rbb.vel_err[-1, 2]
    div_b = z_end < -1.0 and vz_end < 0.0
    L.append(
        _row(
            "B: the baseline's z errors diverge to negative infinity",
            f"status {mbb['status']} at {rbb.t_end:.2f} s; final p_e,z = {z_end:.4g} m, v_e,z = {vz_end:.4g} m/s",
            "yes" if div_b else "NO",
        )
    )
    small = max(ma["torque_max_abs_after_1s"]) < 10.0 and max(ma["torque_reversals_per_s"]) < 10.0
    L.append(
        _row(
            "A: the applied force and torque are bounded; the oscillation is of small amplitude, tolerable in real "
            "maneuvers",
            f"thrust up to {_fmt(ma['thrust_max'])} N ({_fmt(ma['thrust_max_over_weight'])} m g); |tau_n| up to "
            f"{_fmt(ma['torque_max_abs'])} N m, after 1 s {_fmt(ma['torque_max_abs_after_1s'])} N m; torque sign "
            f"changes {_fmt(ma['torque_reversals_per_s'])} per s over the last 10 s",
            "yes" if small else "NO",
        )
    )
    L.append("")
    L.append("## Where the paper's own numbers leave its law's domain\n")
    L.append(
        f"- The initial pitch condition (29) fails in scenario A: see the check below. With the law's domain checks "
        f'strict (`controller.on_barrier_left = "stop"`), scenario A stops at t = {rs.t_end:.4g} s with status '
        f"`{ms['status']}` ({rs.status.reason}). The preset therefore goes on through it with "
        f'`on_barrier_left = "saturate"` (Gamma_1 held at |theta_e| = 0.99 k_theta): in scenario A the barrier was '
        f"left during {ma['barrier_left_steps']} control steps, the first at t = {_fmt(ma['barrier_left_first_t'])} s."
    )
    L.append(
        f"- u_c,z <= 0 (where (21) is meaningless) occurred in {ma['u_cz_nonpositive_steps']} control steps of A, "
        f"{mb['u_cz_nonpositive_steps']} of B; min u_c,z: A {_fmt(ma['u_cz_min'])}, B {_fmt(mb['u_cz_min'])} m/s^2."
    )
    L.append(
        f"- The paper gives no step size. The law only runs at a control period of about 1e-5 s with finite-difference "
        f"derivatives of the attitude command: the presets use sim.dt = sim.control_dt = "
        f"{ra.scenario.sim.control_dt:g} s. The check's discrete-time limit for the attitude loop and the measured "
        f"runs are in docs/design.md."
    )
    L.append("")
    L += _practical_sections(runs)
    L.append("## Conditions (`vtolftc check`)\n")
    for name, conds in checks.items():
        L.append(f"### {name}\n")
        L.append("| condition | holds | numbers | meaning |")
        L.append("|---|---|---|---|")
        for c in conds:
            verdict = {True: "yes", False: "**NO**", None: "n/a"}[c.holds]
            L.append(_row(c.name, verdict, c.numbers, c.meaning))
        L.append("")
    L.append("## Metrics of every run\n")
    L += _side_by_side(runs)
    L.append("## Figures\n")
    for stem, cap in (
        ("fig1_trajectory", "Fig. 1: scenario A, 3-D trajectory"),
        ("fig2_position_yaw", "Fig. 2: scenario A, position and yaw"),
        ("fig3_velocity_error", "Fig. 3: scenario A, velocity errors"),
        ("fig4_force_torque", "Fig. 4: scenario A, applied force and torque"),
        ("fig5_z_comparison", "Fig. 5: scenario B, z errors of rftc and the baseline"),
    ):
        L.append(f"![{cap}](figures/{stem}.png)\n")
    return "\n".join(L) + "\n"
