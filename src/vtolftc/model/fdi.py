"""Rotor-loss detection and isolation from the measured body rates and the rotor commands (``[fdi]``).

No ESC telemetry and no rotor-speed sensor: what a flight controller always has. At every control
step the detector compares the body torque the measured rates imply with the torque the rotors
were commanded to make:

    tau_meas = J (omega_k - omega_{k-1}) / h + omega_bar x J omega_bar + D(omega_bar)   (7), solved for tau
    tau_exp  = B_tau f_e,   f_e the commands of the period through the rotors' lag

(J the controller's model inertia, D its body rate drag where it has one (``vehicle.rate_drag_*``: a
spinning vehicle's yaw drag; left out, it cancels the yaw residual of two opposite rotors lost as the
spin builds up, and a 100 ms spin-down delayed the detection by 6 s), B_tau the torque rows of the
effectiveness matrix, omega_bar the mean of the two rates, f_e each rotor's exact mean thrust over the period under a held command
and a first-order lag, as ``actuators.rotor_thrusts``; each rotor the detector has named is
expected to make nothing). Both pass through one first-order low-pass filter (time constant
``fdi.filter_time_constant``), the expectation as old as the measurement (``sensors.delay``), and
a slow baseline of the residual is subtracted (``fdi.baseline_time_constant``): what drifts. The
baseline follows the residual as it was ``fdi.baseline_delay`` ago (a delay line of
``L.FDI_LINE_SLOTS`` samples, ``baseline_every`` control steps apart) and is frozen while a rotor is
a candidate: a loss is judged against the residual from before it. Following the residual of now, it
took in part of the loss's own residual while the filter built it up (at 0.5 s, a tenth in the 50 ms
that takes), and a 90 % loss showed 0.81. A rotor j that stops producing thrust leaves the residual r = tau_meas - tau_exp = -B_tau,j f_e,j:
a vector along its own column. For each rotor the least squares fit r ~ -mu_j B_tau,j (each
torque axis weighted by 1 / the variance of what is not a loss on it: ``axis_weights``) gives mu_j, the thrust the residual says is missing, its share phi_j = mu_j / f_e,j of the
filtered expected thrust, and the share of |r|^2 the column explains. Each pair of rotors is fitted
the same way (two rotors lost at once). A hypothesis counts only where every rotor in it is expected
to make at least ``fdi.min_expected`` of hover thrust, its columns explain at least ``fdi.fit`` of
the residual, and every phi is in [``fdi.loss_threshold``, 2 - ``fdi.loss_threshold``] (a rotor
lost shows phi = 1 within noise: much more means the residual is another rotor's too, as the
nearest single rotor shows about 1.8 when two adjacent rotors of an octocopter are lost); of those,
the one that explains most is the candidate. A candidate that stays the candidate for
``fdi.persistence`` seconds running is detected: its rotors are
recorded as LOST from that time in the detector's own rotor fault record (``LOOP_FDI_RF``), which
the allocation reads instead of the scenario's faults when ``actuators.isolate`` takes rotors out
at their detection.

Only torques are compared, not thrust: the thrust residual needs the measured acceleration, i.e.
the derivative of the estimated velocity, whose noise (5 cm/s in quad-rotor-fault-noisy, 1 ms
apart) is tens of newtons, far above one rotor's thrust. A rotor whose torque column is zero or
repeats another's (coaxial pairs spinning the same way) cannot be isolated from torques.
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import kernel
from ..base import elementary
from ..base import records as L
from .actuators import ROTOR_LOST, lag_decay
from .airframe import effectiveness

MR = L.MAX_ROTORS
FDI_WORK = MR + 9  # the scratch fdi_step needs
SINGULAR_TOL = 1e-9  # a 2 x 2 normal matrix whose determinant is below this share of its diagonal's product is singular (float32 C build: vtolftc.flight.csource.SINGLE)


@kernel
def _dot(veh, r, w, j):
    """<r, B_tau,j> with the weights ``w``."""
    s = 0.0
    for i in range(3):
        s += w[i] * r[i] * veh[L.VEH_B + (1 + i) * MR + j]
    return s


@kernel
def _col(veh, w, j, k):
    """<B_tau,j, B_tau,k> with the weights ``w``."""
    s = 0.0
    for i in range(3):
        s += w[i] * veh[L.VEH_B + (1 + i) * MR + j] * veh[L.VEH_B + (1 + i) * MR + k]
    return s


@kernel
def _expected(f_cmd, sim, n, fe, held, rf, means):
    """Each rotor's mean thrust over the period just ended (``held``: the command then, ``fe``: its
    thrust at the start, updated to the end), exact for a first-order lag (``lag_factors``); 0 for a
    rotor named lost."""
    for j in range(n):
        c = held[j]
        f0 = fe[j]
        mean = lag_decay(c, f0, sim[L.SIM_FDI_LAG_MEAN], sim[L.SIM_FDI_LAG_MEAN + 1])
        fe[j] = c + (f0 - c) * lag_decay(c, f0, sim[L.SIM_FDI_LAG], sim[L.SIM_FDI_LAG + 1])
        means[j] = 0.0 if int(rf[L.RF_MODE + j]) == ROTOR_LOST else c + (f0 - c) * mean
        held[j] = f_cmd[j]


@kernel
def _detect(lp, stats, zf, j, t):
    """Rotor ``j`` named lost at ``t``: in the detector's fault record, its expectation gone."""
    lp[L.LOOP_FDI_RF + L.RF_MODE + j] = ROTOR_LOST
    lp[L.LOOP_FDI_RF + L.RF_ONSET + j] = t
    zf[j] = 0.0
    if stats[L.STAT_FDI_N] == 0.0:
        stats[L.STAT_FDI_FIRST_T] = t
        stats[L.STAT_FDI_FIRST_ROTOR] = j
    stats[L.STAT_FDI_N] += 1.0
    stats[L.STAT_FDI_MASK] += 2.0**j


@kernel
def _measured_torque(w, om, veh, h, wb, out):
    """The body torque over the period the rates ``om`` -> ``w`` imply: (7) solved for tau,
    J (w - om) / h + w_bar x J w_bar + D(w_bar) with w_bar their mean, J and D the (model) vehicle's
    inertia and body rate drag."""
    jx = veh[L.VEH_J : L.VEH_J + 9]
    for i in range(3):
        wb[i] = 0.5 * (w[i] + om[i])
    for i in range(3):
        i1 = (i + 1) % 3
        i2 = (i + 2) % 3
        jd = 0.0
        jw1 = 0.0
        jw2 = 0.0
        for c in range(3):
            jd += jx[3 * i + c] * (w[c] - om[c]) / h
            jw1 += jx[3 * i2 + c] * wb[c]
            jw2 += jx[3 * i1 + c] * wb[c]
        out[i] = jd + wb[i1] * jw1 - wb[i2] * jw2  # (omega x J omega)_i = w_i1 (J w)_i2 - w_i2 (J w)_i1
        if veh[L.VEH_RATE_DRAG_ON] != 0.0:
            out[i] += (veh[L.VEH_RATE_DRAG_LIN + i] + veh[L.VEH_RATE_DRAG_QUAD + i] * abs(wb[i])) * wb[i]


@kernel
def _best_hypothesis(veh, sim, rf, zf, r, wt, n, rr):
    """The rotor (j < MR) or the pair (MR + j MR + k) whose loss best explains the residual ``r``
    (weights ``wt``, weighted square ``rr``), -1 for none; and the largest missing share a single
    well-fitting rotor shows (``fdi_peak_share``)."""
    floor = sim[L.SIM_FDI_MIN_EXPECTED]
    fit = sim[L.SIM_FDI_FIT] * rr
    lo = sim[L.SIM_FDI_THRESHOLD]
    hi = sim[L.SIM_FDI_MAX_SHARE]  # a rotor lost shows phi = 1 within noise; more is another rotor's residual too
    best = -1.0  # the best fit (the explained weighted square) of a hypothesis whose every phi is in [lo, hi]
    cand = -1
    peak = -math.inf
    for j in range(n):  # one rotor lost
        if int(rf[L.RF_MODE + j]) == ROTOR_LOST or zf[j] < floor:
            continue
        bb = _col(veh, wt, j, j)
        if not bb > 0.0:
            continue
        rb = _dot(veh, r, wt, j)
        phi = -rb / bb / zf[j]
        explained = rb * rb / bb
        if explained >= fit:
            peak = max(peak, phi)
            if lo <= phi <= hi and explained > best:
                best = explained
                cand = j
    for j in range(n):  # two at once
        if int(rf[L.RF_MODE + j]) == ROTOR_LOST or zf[j] < floor:
            continue
        for k in range(j + 1, n):
            if int(rf[L.RF_MODE + k]) == ROTOR_LOST or zf[k] < floor:
                continue
            a11 = _col(veh, wt, j, j)
            a12 = _col(veh, wt, j, k)
            a22 = _col(veh, wt, k, k)
            det = a11 * a22 - a12 * a12
            if not det > SINGULAR_TOL * a11 * a22:
                continue  # the two columns are (nearly) parallel: not told apart
            rj = _dot(veh, r, wt, j)
            rk = _dot(veh, r, wt, k)
            pj = -(a22 * rj - a12 * rk) / det / zf[j]
            pk = -(a11 * rk - a12 * rj) / det / zf[k]
            explained = -(pj * zf[j] * rj + pk * zf[k] * rk)
            if explained >= fit and lo <= pj <= hi and lo <= pk <= hi and explained > best:
                best = explained
                cand = MR + j * MR + k
    return cand, peak


@kernel
def fdi_step(xm, t, n_ctrl, f_cmd, sim, veh, lp, stats, work):
    """One control step of the detector, after the allocation: ``xm`` the state as measured now,
    ``f_cmd`` the commands just allocated (held over the coming period), ``veh`` the vehicle as the
    controller knows it, ``lp`` the loop state (its ``LOOP_FDI_*`` fields), ``work`` (FDI_WORK,)
    scratch. Returns the number of rotors detected at this step."""
    n = int(veh[L.VEH_N_ROTORS])
    h = sim[L.SIM_DT] * sim[L.SIM_CTRL_EVERY]
    rf = lp[L.LOOP_FDI_RF : L.LOOP_FDI_RF + L.N_RF]
    fe = lp[L.LOOP_FDI_FE : L.LOOP_FDI_FE + MR]
    zf = lp[L.LOOP_FDI_ZF : L.LOOP_FDI_ZF + MR]
    zm = lp[L.LOOP_FDI_ZM : L.LOOP_FDI_ZM + 3]
    om = lp[L.LOOP_FDI_OMEGA : L.LOOP_FDI_OMEGA + 3]
    held = lp[L.LOOP_FDI_HELD_CMD : L.LOOP_FDI_HELD_CMD + MR]
    ring = lp[L.LOOP_FDI_RING : L.LOOP_FDI_RING + (L.MAX_DELAY + 1) * MR]
    w = xm[L.X_W : L.X_W + 3]
    if n_ctrl == 0:  # the rotors start at their first command; nothing to compare yet
        for j in range(n):
            fe[j] = f_cmd[j]
            held[j] = f_cmd[j]
        for i in range(3):
            om[i] = w[i]
        return 0
    means = work[0:MR]
    _expected(f_cmd, sim, n, fe, held, rf, means)
    delay = int(sim[L.SIM_DELAY])
    slot = n_ctrl % (delay + 1)
    old = (n_ctrl - delay if n_ctrl >= delay else 0) % (delay + 1)
    for j in range(n):
        ring[slot * MR + j] = means[j]
    a = elementary.exp(-h / sim[L.SIM_FDI_TAU])
    for j in range(n):
        zf[j] = a * zf[j] + (1.0 - a) * (0.0 if int(rf[L.RF_MODE + j]) == ROTOR_LOST else ring[old * MR + j])
    _measured_torque(w, om, veh, h, work[MR : MR + 3], work[MR + 3 : MR + 6])
    for i in range(3):
        om[i] = w[i]
        zm[i] = a * zm[i] + (1.0 - a) * work[MR + 3 + i]
    # the residual: measured minus expected torque, less its slow baseline
    r = work[MR + 6 : MR + 9]
    base = lp[L.LOOP_FDI_BASE : L.LOOP_FDI_BASE + 3]
    tb = sim[L.SIM_FDI_BASE_TAU]
    b = elementary.exp(-h / tb) if tb > 0.0 else 1.0
    armed = t >= sim[L.SIM_FDI_ARM]
    every = int(sim[L.SIM_FDI_BASE_EVERY])
    line = lp[L.LOOP_FDI_LINE : L.LOOP_FDI_LINE + L.FDI_LINE_SLOTS * 3]
    out = lp[L.LOOP_FDI_LINE_OUT : L.LOOP_FDI_LINE_OUT + 3]
    sample = every > 0 and n_ctrl % every == 0
    at = 3 * ((n_ctrl // every) % L.FDI_LINE_SLOTS) if every > 0 else 0  # the line's slot a sample goes to
    for i in range(3):
        raw = zm[i]
        for j in range(n):
            raw -= veh[L.VEH_B + (1 + i) * MR + j] * zf[j]
        r[i] = raw - base[i]
        if every > 0:  # the baseline follows the residual of baseline_delay ago, held between samples (the
            if sample:  # line starts empty: zeros, which hold the baseline at its start, 0, until it is full)
                out[i] = line[at + i]
                line[at + i] = raw
            follow = out[i]
        else:
            follow = raw
        if lp[L.LOOP_FDI_CAND] < 0.0:
            base[i] = b * base[i] + (1.0 - b) * follow  # what drifts, not a candidate's residual
    if not armed:
        return 0
    wt = sim[L.SIM_FDI_W : L.SIM_FDI_W + 3]
    rr = wt[0] * r[0] * r[0] + wt[1] * r[1] * r[1] + wt[2] * r[2] * r[2]
    if not rr > 0.0:
        return 0
    cand, peak = _best_hypothesis(veh, sim, rf, zf, r, wt, n, rr)
    if stats[L.STAT_FDI_N] == 0.0 and peak > stats[L.STAT_FDI_PEAK]:
        stats[L.STAT_FDI_PEAK] = peak
    if cand < 0:
        lp[L.LOOP_FDI_CAND] = -1.0
        lp[L.LOOP_FDI_HOLD] = 0.0
        return 0
    if int(lp[L.LOOP_FDI_CAND]) == cand:
        lp[L.LOOP_FDI_HOLD] += 1.0
    else:
        lp[L.LOOP_FDI_CAND] = cand
        lp[L.LOOP_FDI_HOLD] = 1.0
    if lp[L.LOOP_FDI_HOLD] * h < sim[L.SIM_FDI_PERSIST] - 0.5 * h:
        return 0
    lp[L.LOOP_FDI_CAND] = -1.0
    lp[L.LOOP_FDI_HOLD] = 0.0
    if cand < MR:
        _detect(lp, stats, zf, cand, t)
        return 1
    _detect(lp, stats, zf, (cand - MR) // MR, t)
    _detect(lp, stats, zf, (cand - MR) % MR, t)
    return 2


def pack_fdi(flown, sim) -> None:
    """The ``[fdi]`` section of the scenario ``flown`` into the simulation record ``sim`` (in place)."""
    fd = flown.fdi
    sim[L.SIM_FDI_ON] = 1.0 if flown.fdi_on() else 0.0
    sim[L.SIM_FDI_ISOLATE] = 1.0 if flown.isolates_at_detection() else 0.0
    sim[L.SIM_FDI_TAU] = fd.filter_time_constant
    sim[L.SIM_FDI_THRESHOLD] = fd.loss_threshold
    sim[L.SIM_FDI_MAX_SHARE] = fd.max_share
    sim[L.SIM_FDI_BASE_TAU] = fd.baseline_time_constant
    sim[L.SIM_FDI_BASE_EVERY] = baseline_every(fd.baseline_delay, flown.sim.control_dt)
    model = flown.model_vehicle()  # hover thrust per rotor as the controller knows the vehicle
    hover = model.mass * model.gravity / model.n_rotors
    sim[L.SIM_FDI_MIN_EXPECTED] = fd.min_expected * hover
    sim[L.SIM_FDI_W : L.SIM_FDI_W + 3] = axis_weights(effectiveness(flown.vehicle), hover, residual_noise(flown, model))
    a = flown.actuators
    h = flown.sim.control_dt
    for i, tc in enumerate((a.time_constant, a.time_constant_down or a.time_constant)):
        sim[L.SIM_FDI_LAG + i], sim[L.SIM_FDI_LAG_MEAN + i] = lag_factors(tc, h)
    sim[L.SIM_FDI_FIT] = fd.fit
    sim[L.SIM_FDI_PERSIST] = fd.persistence
    sim[L.SIM_FDI_ARM] = fd.arm_time


def baseline_every(delay: float, h: float) -> int:
    """Control steps between the samples of the baseline's delay line (``L.FDI_LINE_SLOTS`` of them) for a
    delay of at least ``delay`` [s] at the control period ``h`` [s]; 0 for none."""
    if delay <= 0.0:
        return 0
    return max(1, math.ceil(delay / (L.FDI_LINE_SLOTS * h) - 1e-9))


MODEL_ERROR = 0.1  # the residual's model error, a share of one rotor's torque at hover (axis_weights)


def lag_factors(tc: float, h: float) -> tuple[float, float]:
    """A first-order lag of time constant ``tc`` over a period ``h`` under a held command c, from f0:
    f(h) = c + (f0 - c) e and the period's mean c + (f0 - c) m; returns (e, m) = (exp(-h/tc),
    tc/h (1 - exp(-h/tc))), (0, 0) without lag."""
    if tc <= 0.0:
        return 0.0, 0.0
    e = math.exp(-h / tc)
    return e, tc / h * (1.0 - e)


def axis_weights(b: np.ndarray, hover: float, noise: np.ndarray) -> np.ndarray:
    """The least squares' weight per torque axis, 1 / the variance of what is not a rotor's loss on it:
    the gyro noise through the filtered derivative (``noise``, ``residual_noise``) and a model error of
    MODEL_ERROR of the largest torque one rotor makes on that axis at ``hover`` (``b``: the 4 x n
    effectiveness; 0 for an axis no rotor moves). Without noise each axis counts by its own scale, so
    yaw counts as much as roll and pitch; with it, an axis whose noise hides a rotor's torque (yaw, on
    a large frame) counts little."""
    m = np.abs(b[1:4]).max(axis=1)
    v = (MODEL_ERROR * m * hover) ** 2 + np.asarray(noise) ** 2
    return np.where((m > 0.0) & (v > 0.0), 1.0 / np.where(v > 0.0, v, 1.0), 0.0)


def residual_noise(flown, model) -> np.ndarray:
    """The standard deviation of the filtered torque residual that white gyro noise (``sensors.rate_std``,
    sigma per axis) makes, per body axis [N m]: u_k = J_ii (n_k - n_k-1) / h has autocovariance 2 c^2 at
    lag 0 and -c^2 at lag 1 (c = J_ii sigma / h); through the filter's impulse response (1 - a) a^m its
    variance is 2 c^2 (1 - a)^2 / (1 + a). 0 with exact sensors."""
    if flown.sensors.model != "noisy":
        return np.zeros(3)
    h = flown.sim.control_dt
    a = math.exp(-h / flown.fdi.filter_time_constant)
    gain = 2.0 * (1.0 - a) ** 2 / (1.0 + a)
    jd = np.diag(model.J)
    return jd * np.asarray(flown.sensors.rate_std) / h * math.sqrt(gain)
