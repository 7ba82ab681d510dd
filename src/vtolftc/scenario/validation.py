"""Checks of a whole scenario across its keys (``validate``), what is legal but almost surely not
meant (``scenario_warnings``), and the size of a run's log."""

from __future__ import annotations

import math

import numpy as np

from ..base import records as L
from ..base.expressions import evaluate_terms, parse_terms
from ..base.windows import MIN_WINDOW_S, MIN_WINDOW_SAMPLES, window_too_short
from ..errors import ConfigError
from ..model import airframe
from .sections import Sim


def validate(scn) -> None:
    """Checks across keys: the time grid, the initial pitch, the fault ranges over the horizon."""
    s = scn.sim
    _multiple("sim.control_dt", s.control_dt, s.dt, "sim.dt")
    _multiple("sim.log_dt", s.log_dt, s.control_dt, "sim.control_dt")
    if s.control_dt > s.t_final:
        raise ConfigError("sim.control_dt", s.control_dt, f"at most sim.t_final = {s.t_final:g}")
    if s.t_final / s.dt > MAX_STEPS:
        raise ConfigError(
            "sim.dt", s.dt, f"a step giving at most {MAX_STEPS:.0e} steps over sim.t_final = {s.t_final:g}"
        )
    n = round(s.t_final / s.dt)
    if abs(s.t_final / s.dt - n) > 1e-9 * max(1.0, n):
        raise ConfigError(
            "sim.t_final",
            s.t_final,
            f"a whole multiple of sim.dt = {s.dt:g} (a run takes whole steps; e.g. {n * s.dt:.10g} or {(n + 1) * s.dt:.10g})",
        )
    mib = log_bytes(s) / 2**20
    if mib > s.log_limit_mib:
        rows = log_rows(s)
        need = s.log_dt * mib / s.log_limit_mib
        raise ConfigError(
            "sim.log_dt",
            s.log_dt,
            f"a log period that keeps the log within sim.log_limit_mib = {s.log_limit_mib:g} MiB: {rows:,} rows of "
            f"{L.N_LOG} columns need {mib:,.0f} MiB (raise sim.log_dt to about {need:.3g} s, or sim.log_limit_mib)",
        )
    if scn.disturbance.seed != int(scn.disturbance.seed):
        raise ConfigError("disturbance.seed", scn.disturbance.seed, "a whole number >= 0")
    se = scn.sensors
    if se.seed != int(se.seed):
        raise ConfigError("sensors.seed", se.seed, "a whole number >= 0")
    if se.delay > 0.0:
        _multiple("sensors.delay", se.delay, s.control_dt, "sim.control_dt")
        if round(se.delay / s.control_dt) > 50:
            raise ConfigError("sensors.delay", se.delay, f"at most 50 control periods ({50 * s.control_dt:g} s)")
    if se.gyro_range_dps > 0.0 and se.model != "noisy":
        raise ConfigError("sensors.gyro_range_dps", se.gyro_range_dps,
                          "0 with sensors.model = 'exact' (a gyro range clips measured rates: set model = 'noisy', "
                          "its noise may be 0)")  # fmt: skip
    v = scn.vehicle
    if v.rotor_inertia > 0.0:
        if not v.thrust_coefficient > 0.0:
            raise ConfigError("vehicle.thrust_coefficient", v.thrust_coefficient,
                              "k_f > 0 [N s^2/rad^2] with vehicle.rotor_inertia > 0 (the rotors' speeds come from it)")  # fmt: skip
        if scn.actuators.model != "rotors":
            raise ConfigError("vehicle.rotor_inertia", v.rotor_inertia,
                              "0 with actuators.model = 'ideal' (the gyroscopic torque needs the rotor thrusts: "
                              "set actuators.model = 'rotors')")  # fmt: skip
    if scn.fdi.model == "on" and scn.actuators.model != "rotors":
        raise ConfigError("fdi.model", scn.fdi.model,
                          "'off' with actuators.model = 'ideal' (the detector compares the body's rates with the rotor "
                          "commands: set actuators.model = 'rotors')")  # fmt: skip
    if scn.actuators.isolate == "detection" and not scn.fdi_on():
        raise ConfigError("actuators.isolate", "detection",
                          "'auto', 'onset' or 'never' with fdi.model = 'off' (rotors leave at their detection only "
                          "where the detector runs: set fdi.model = 'on')")  # fmt: skip
    if scn.fdi.persistence < s.control_dt:
        raise ConfigError("fdi.persistence", scn.fdi.persistence, f">= sim.control_dt ({s.control_dt:g} s)")
    theta0 = scn.initial.euler[1]
    if abs(theta0) >= math.pi / 2:
        raise ConfigError("initial.euler[1]", theta0, "a pitch in (-pi/2, pi/2)")
    if scn.disturbance.kind in ("constant", "sinusoid"):
        for part in ("force", "torque"):
            for i, v in enumerate(getattr(scn.disturbance, part)):
                if isinstance(v, str):
                    raise ConfigError(f"disturbance.{part}[{i}]", v, f"a number for kind '{scn.disturbance.kind}'")
    from ..control.registry import LAWS

    _check_controller_name(scn.controller.name)
    for law in LAWS:  # each law's checks across its keys
        if law.check is not None:
            law.check(scn)
    a, f = scn.actuators, scn.faults
    if a.model == "rotors":
        f_max = a.f_max(scn.vehicle)
        if a.f_min >= f_max:
            raise ConfigError(
                "actuators.f_min", a.f_min, f"a thrust below f_max = thrust_to_weight m g / {scn.vehicle.n_rotors} = {f_max:.4g} N",
            )
        if a.thrust_to_weight <= 1.0:
            raise ConfigError(
                "actuators.thrust_to_weight", a.thrust_to_weight, "a number > 1 (the rotors must lift m g)"
            )
        for j, (mode, v) in enumerate(zip(f.rotor_mode, f.rotor_stuck_value, strict=True)):
            if mode == "stuck" and not a.f_min <= v <= f_max:
                raise ConfigError(
                    f"faults.rotor_stuck_value[{j}]", v, f"a thrust in [f_min, f_max] = [{a.f_min:g}, {f_max:.4g}] N"
                )
    _efficiency_range(scn)


MAX_STEPS = 5e8  # about 12 minutes of the compiled loop


def log_rows(s: Sim) -> int:
    """Rows of the time-series log of a run of ``s``: one per log_dt, the first and the last."""
    n = round(s.t_final / s.dt)
    return n // round(s.log_dt / s.dt) + 2


def log_bytes(s: Sim) -> int:
    return log_rows(s) * L.N_LOG * 8


def scenario_warnings(scn) -> list[str]:
    """Legal settings that are almost surely not what was meant."""
    out = []
    s, f = scn.sim, scn.faults
    wrench = [f.eps, *f.eps_tau, f.T_d, *f.tau_d]
    if any(parse_terms(e, "faults") for e in wrench) and f.onset >= s.t_final:
        out.append(f"faults.onset = {f.onset:g} s is at or after sim.t_final = {s.t_final:g} s: the faults never act")
    for j, t in enumerate(f.rotor_onsets()):
        acts = (
            parse_terms(f.rotor_eps[j], "faults") or parse_terms(f.rotor_bias[j], "faults") or f.rotor_mode[j] != "ok"
        )
        if acts and t >= s.t_final:
            out.append(
                f"rotor {j + 1}'s fault onset {t:g} s is at or after sim.t_final = {s.t_final:g} s: it never acts"
            )
    arm = scn.fdi.arm_time
    if scn.fdi_on():
        for j, (t, mode) in enumerate(zip(f.rotor_onsets(), f.rotor_mode, strict=True)):
            if mode == "lost" and t < min(arm, s.t_final):
                out.append(
                    f"rotor {j + 1} is lost at {t:g} s, before fdi.arm_time = {arm:g} s: the detector judges nothing "
                    "before then and meanwhile its baseline takes the loss in, so the rotor may never be named "
                    f"(docs/rotor-loss.md, Limits); set fdi.arm_time <= {t:g} if the start is calm"
                )
    v = scn.vehicle
    if scn.actuators.model == "rotors":  # the most yaw torque of each sign at hover, every rotor in
        room = airframe.unheld_yaw(v, scn.actuators.f_min, scn.actuators.f_max(v))
        if room is not None:
            spin = "".join("P" if x > 0 else "N" for x in airframe.spins(v))
            why = (f"a yaw torque of {-room:.3g} N m that no thrusts cancel" if room < 0.0
                   else "no yaw torque of one sign to spare")  # fmt: skip
            out.append(
                f"with every rotor in, the airframe cannot hold yaw: at hover its rotors (spin {spin}) leave {why}, "
                "so it turns or spins up from the start; `vtolftc check` prints its controllability"
            )
    if scn.actuators.model != "rotors" and airframe.tilted(v):
        out.append(
            f"vehicle.rotor_axes tilts rotors, but actuators.model = {scn.actuators.model!r} applies the wrench without "
            "rotor thrusts, so their body-x/y push is not simulated; set actuators.model = 'rotors'"
        )
    onset = f.first_onset()
    w0 = onset + scn.metrics.settle_time
    if onset < s.t_final and window_too_short(s.t_final - w0, (s.t_final - w0) / s.dt + 1):
        out.append(
            f"the settled window [first onset + metrics.settle_time, t_final] = [{w0:g}, {s.t_final:g}] s is "
            f"{'empty' if s.t_final <= w0 else 'too short'} (an RMS needs {MIN_WINDOW_S:g} s and "
            f"{MIN_WINDOW_SAMPLES} steps): pos_err_rms_settled and recovered will be None; "
            f"set sim.t_final >= {w0 + MIN_WINDOW_S:g} s or a shorter metrics.settle_time"
        )
    rows = log_rows(s)
    if rows < 12:
        out.append(f"sim.log_dt = {s.log_dt:g} s keeps only {rows} rows of the time series over {s.t_final:g} s")
    eig = np.sort(np.linalg.eigvalsh(scn.vehicle.J))
    if eig[0] + eig[1] < eig[2] * (1.0 - 5e-2):
        out.append(
            f"vehicle.inertia: principal moments {eig.tolist()} break the triangle inequality "
            "J1 + J2 >= J3 of a rigid body by more than 5 %"
        )
    return out


def _multiple(key: str, value: float, base: float, base_key: str) -> None:
    ratio = value / base
    if abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio) or round(ratio) < 1:
        raise ConfigError(key, value, f"a whole multiple of {base_key} = {base:g}")


SIGNAL_MAX = 1e6  # [N or N m]: a hundred times the weight of a one-tonne vehicle


def _efficiency_range(scn) -> None:
    """Every signal stays finite over the horizon; loss-of-efficiency signals stay in [0, 1) over
    [onset, t_final] (Assumption 1, (13)-(14)); every bias and disturbance (as scaled by
    ``disturbance.scale``) within +-SIGNAL_MAX."""
    f, d = scn.faults, scn.disturbance
    loe = [("faults.eps", f.eps, f.onset)]
    loe += [(f"faults.eps_tau[{i}]", e, f.onset) for i, e in enumerate(f.eps_tau)]
    loe += [
        (f"faults.rotor_eps[{i}]", e, t) for i, (e, t) in enumerate(zip(f.rotor_eps, f.rotor_onsets(), strict=True))
    ]
    other = [("faults.T_d", f.T_d, f.onset)]
    other += [(f"faults.tau_d[{i}]", e, f.onset) for i, e in enumerate(f.tau_d)]
    other += [
        (f"faults.rotor_bias[{i}]", e, t) for i, (e, t) in enumerate(zip(f.rotor_bias, f.rotor_onsets(), strict=True))
    ]
    if d.kind in ("constant", "expression"):
        other += [(f"disturbance.force[{i}]", e, 0.0) for i, e in enumerate(d.force)]
        other += [(f"disturbance.torque[{i}]", e, 0.0) for i, e in enumerate(d.torque)]
    elif d.kind == "sinusoid":  # the values are amplitudes
        for part in ("force", "torque"):
            for i, amp in enumerate(getattr(d, part)):
                _magnitude(f"disturbance.{part}[{i}]", amp, abs(float(amp)) * d.scale, "amplitude x disturbance.scale")
    since = f.clock == "since_onset"
    for key, expr, t0 in loe + other:
        terms = parse_terms(expr, key)
        if not terms:
            continue
        times = np.linspace(t0, max(t0, scn.sim.t_final), 4001)  # from the onset: the channel acts on all of them
        since_onset = since and not key.startswith("disturbance")
        vals = evaluate_terms(terms, times - t0 if since_onset else times)  # t in the expression, as the loop's
        bad = ~np.isfinite(vals)
        if bad.any():
            k = int(np.argmax(bad))
            raise ConfigError(
                key, expr, f"a signal that stays finite up to sim.t_final; it overflows at t = {times[k]:.4g} s"
            )
        if (key, expr, t0) not in loe:
            scale = d.scale if key.startswith("disturbance") else 1.0
            k = int(np.argmax(np.abs(vals)))
            _magnitude(key, expr, abs(vals[k]) * scale, f"at t = {times[k]:.4g} s" + (", scaled" if scale != 1 else ""))
            continue
        k_lo, k_hi = int(np.argmin(vals)), int(np.argmax(vals))
        if vals[k_lo] < 0.0:
            raise ConfigError(
                key, expr, f"a loss of efficiency in [0, 1); it is {vals[k_lo]:.4g} at t = {times[k_lo]:.4g} s"
            )
        if vals[k_hi] >= 1.0:
            raise ConfigError(
                key, expr, f"a loss of efficiency in [0, 1); it is {vals[k_hi]:.4g} at t = {times[k_hi]:.4g} s"
            )


def _magnitude(key: str, expr, size: float, where: str) -> None:
    if size > SIGNAL_MAX:
        raise ConfigError(
            key, expr, f"a bias or disturbance within +-{SIGNAL_MAX:g} (N or N m); it reaches {size:.4g} ({where})"
        )


def _check_controller_name(name: str) -> None:
    """``controller.name``: a registered controller, the text of a Python controller (parsed, not
    imported: that happens when it flies), or the label of a Python object a run recorded."""
    from ..control import python_spec
    from ..control.registry import CONTROLLERS

    if name in CONTROLLERS or python_spec.is_object_label(name):
        return
    if python_spec.is_python_spec(name):
        python_spec.parse(name, "controller.name")
        return
    raise ConfigError(
        "controller.name",
        name,
        "one of " + ", ".join(repr(k) for k in CONTROLLERS) + f", or a controller written in Python, {python_spec.FORM}",
    )
