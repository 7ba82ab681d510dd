"""Every metric of ``SimulationResult.metrics()`` declared once: its unit, its window and its meaning.

``vtolftc metrics`` prints this table, docs/metrics.md holds it (a test keeps the two equal), a run's
metrics.json carries each metric's unit and window resolved to the run's times (``about``), and
COMPARE.md and the campaign reports name them from here.

Windows (``t_end`` is the time of the run's last state; onset the first fault onset):

* ``run``: every control step of [0, t_end];
* ``after_1s``: the control steps of [1 s, t_end] (the start-up transient left out);
* ``fault``: [onset, t_end] (integration steps for the error, control steps for the rotor commands);
* ``settled``: the integration steps of [onset + metrics.settle_time, t_end]; None when that
  window is shorter than 2 s or holds fewer than 100 steps (``sim.windows``);
* ``tail``: the last 10 s of the run, [max(0, t_end - 10 s), t_end], from the log;
* ``end``: the last state, at t_end;
* ``-``: not a measurement over time (a setting, a label, a time or a count of the run).
"""

from __future__ import annotations

from dataclasses import dataclass

from ..base import records as L
from ..base.windows import TAIL_S


@dataclass(frozen=True)
class MetricDef:
    unit: str
    window: str
    meaning: str


_M = MetricDef
METRICS: dict[str, MetricDef] = {
    "scenario": _M("-", "-", "the scenario's name"),
    "controller": _M("-", "-", "the controller's name"),
    "status": _M("-", "-", "why the run ended (completed: it reached sim.t_final)"),
    "status_reason": _M("-", "-", "the status in words"),
    "controller_error": _M("-", "-", "a Python controller's mistake, in one line (only with status controller_error)"),
    "recovered": _M("-", "settled", "completed and pos_err_rms_settled < metrics.recovered_rms; None without a window"),
    "t_end": _M("s", "-", "time of the last state"),
    "t_final": _M("s", "-", "the horizon sim.t_final"),
    "dt": _M("s", "-", "integration step sim.dt"),
    "control_dt": _M("s", "-", "control period sim.control_dt"),
    "settle_time": _M("s", "-", "metrics.settle_time: the settled window starts this long after the onset"),
    "recovered_rms": _M("m", "-", "metrics.recovered_rms: the recovered verdict's threshold"),
    "steps": _M("-", "-", "integration steps taken"),
    "wall_time_s": _M("s", "-", "wall-clock time of the compiled loop, without compile_time_s"),
    "compile_time_s": _M("s", "-", "wall-clock time of the loop's first call (loading or compiling it)"),
    "steps_per_s": _M("1/s", "-", "integration steps per wall-clock second"),
    "pos_err_final": _M("m", "end", "norm of p - p_r"),
    "pos_err_final_xyz": _M("m", "end", "p - p_r per axis (x, y, z)"),
    "yaw_err_final": _M("rad", "end", "abs(psi - psi_r), wrapped to [-pi, pi)"),
    "pos_err_rms_settled": _M("m", "settled", "RMS of the norm of p - p_r"),
    "pos_err_peak_after_fault": _M("m", "fault", "largest norm of p - p_r"),
    "alt_drop_max_after_fault": _M("m", "fault", "largest p_r,z - p_z: how far below its reference the vehicle went (0: never below)"),
    "fault_onset": _M(
        "s", "-", "the first onset of a fault that acts (None: no fault acts, one of size zero included; the windows then start at faults.onset)"
    ),
    "thrust_max": _M("N", "run", "largest demanded thrust T_n (20)"),
    "thrust_max_over_weight": _M("-", "run", "thrust_max / (m g)"),
    "torque_max_abs": _M("N m", "run", "largest abs(tau_n) of (28), per axis"),
    "torque_max_abs_after_1s": _M("N m", "after_1s", "largest abs(tau_n), per axis"),
    "torque_reversals_per_s": _M("1/s", "tail", "sign changes of tau_n per second, per axis"),
    "torque_increment_rms_after_1s": _M("N m", "after_1s", "RMS of the change of tau_n between control steps, per axis"),
    "u_cz_min": _M("m/s^2", "run", "smallest u_c,z of (23) (the extraction (21) needs u_c,z > 0)"),
    "u_cz_nonpositive_steps": _M("-", "run", "control steps with u_c,z <= 0"),
    "u_cz_nonpositive_first_t": _M("s", "run", "first time u_c,z <= 0 (None: never)"),
    "barrier_left_steps": _M("-", "run", "control steps with abs(theta_e) >= k_theta (outside the barrier of (26))"),
    "barrier_left_first_t": _M("s", "run", "first time outside the barrier (None: never)"),
    "theta_abs_max": _M("rad", "run", "largest abs(theta) (integration steps)"),
    "force_limit_fraction": _M("-", "run", "share of control steps whose force command met its limit"),
    "actuators": _M("-", "-", "actuators.model: ideal (no rotor limits) or rotors"),
    "fdi_detected_t": _M("s", "run", "time of the detector's first detection ([fdi]; None: none)"),
    "fdi_rotor": _M("-", "run", "the rotor it named first (1-based; None: none)"),
    "fdi_rotors": _M("-", "run", "every rotor it named (1-based)"),
    "fdi_delay_s": _M("s", "run", "fdi_detected_t minus the onset of the first rotor lost (None: no loss or none detected)"),
    "fdi_false_alarm": _M("-", "run", "whether it named a rotor that was not lost, or named one before any was"),
    "fdi_peak_share": _M(
        "-", "run", "largest missing share of expected thrust a well-fitting rotor showed before any detection "
        "(fault-free: the margin to fdi.loss_threshold)"
    ),
    "rotor_cmd_min": _M("N", "run", "smallest rotor command per rotor, after allocation"),
    "rotor_cmd_max": _M("N", "run", "largest rotor command per rotor, after allocation"),
    "rotor_cmd_max_after_fault": _M("N", "fault", "largest rotor command per rotor"),
    "rotor_cmd_min_after_fault": _M("N", "fault", "smallest rotor command per rotor"),
    "rotor_thrust_min": _M("N", "run", "smallest thrust a rotor produced (after lag, faults and limits)"),
    "rotor_thrust_max": _M("N", "run", "largest thrust a rotor produced"),
    "rotor_f_min": _M("N", "-", "the rotor's lower limit actuators.f_min"),
    "rotor_f_max": _M("N", "-", "the rotor's upper limit"),
    "rotor_saturation_fraction": _M("-", "run", "share of control steps with a rotor command at a limit"),
    "rotor_saturation_fraction_after_1s": _M("-", "after_1s", "share of control steps with a rotor command at a limit"),
    "rotor_utilisation_max": _M("-", "run", "largest rotor command / f_max"),
    "rotor_utilisation_max_after_fault": _M("-", "fault", "largest rotor command / f_max"),
    "rotor_isolation": _M(
        "-", "-", "how a faulted rotor leaves the allocation (actuators.isolate): 'oracle' (at the fault's onset as the "
        "scenario states it, no detection) or 'never'"
    ),
    "rotors_isolated": _M("-", "run", "the rotors (1-based) taken out of the allocation during the run"),
    "unallocated_max_abs": _M("N, N m", "run", "largest abs(desired - allocated) of [T, tau_x, tau_y, tau_z]"),
    "unallocated_max_abs_after_fault": _M(
        "N, N m", "fault", "largest abs(desired - allocated) of [T, tau_x, tau_y, tau_z] (the start-up left out)"
    ),
}

LAW_METRICS = L.LAW_METRICS  # the metrics of a law's internals (base.records): defined by the laws that declare them
NOT_DEFINED = "not defined for this law"

WINDOWS = {
    "run": "[0, t_end]",
    "after_1s": "[1 s, t_end]",
    "fault": "[onset, t_end]",
    "settled": "[onset + metrics.settle_time, t_end]",
    "tail": f"[t_end - {TAIL_S:g} s, t_end]",
    "end": "t_end",
    "-": "-",
}


def window_bounds(window: str, t_end: float, onset: float, settle_time: float) -> list[float] | None:
    """The window's [start, end] in seconds for a run that ended at ``t_end`` (None: not a window,
    or a window the run never reached)."""
    start = {
        "run": 0.0,
        "after_1s": 1.0,
        "fault": onset,
        "settled": onset + settle_time,
        "tail": max(0.0, t_end - TAIL_S),
        "end": t_end,
    }.get(window)
    if start is None or start > t_end:
        return None
    return [start, t_end]


def about(names, t_end: float, onset: float, settle_time: float, undefined=()) -> dict[str, dict]:
    """Unit and window (resolved to seconds) of each of ``names`` that is declared; those in
    ``undefined`` (law-internal metrics the law that flew does not define) say so in their meaning."""
    out = {}
    for n in names:
        d = METRICS.get(n)
        if d is None:
            continue
        meaning = f"{NOT_DEFINED} ({d.meaning})" if n in undefined else d.meaning
        out[n] = {"unit": d.unit, "window": WINDOWS[d.window], "window_s": window_bounds(d.window, t_end, onset, settle_time),
                  "meaning": meaning}  # fmt: skip
    return out


def window_text(window: str, onset: float, settle_time: float) -> str:
    """A window in the times of a scenario, its end written ``end``: e.g. ``[20 s, end]``."""
    return {
        "run": "[0, end]",
        "after_1s": "[1 s, end]",
        "fault": f"[{onset:g} s, end]",
        "settled": f"[{onset + settle_time:g} s, end]",
        "tail": f"last {TAIL_S:g} s",
        "end": "end",
    }.get(window, "-")


def table() -> str:
    """The Markdown table of every metric (docs/metrics.md, ``vtolftc metrics``)."""
    lines = ["| metric | unit | window | meaning |", "|---|---|---|---|"]
    for n, d in METRICS.items():
        lines.append(f"| `{n}` | {d.unit} | {WINDOWS[d.window]} | {d.meaning} |")
    return "\n".join(lines) + "\n"
