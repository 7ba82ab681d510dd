"""Wind: a steady wind, a (1 - cos) gust and Dryden turbulence, and the drag they put on the vehicle.

The air moves at w(t) = steady + gust(t) + turbulence(t) (earth frame). The vehicle feels
F = -c_lin (v - w) - 1/2 rho CdA |v - w| (v - w) (``vehicle.drag_linear``, rotor drag, and
``vehicle.drag_area``, the body's Cd A; both 0 by default: no wind force at all), added to d_f of (5)
at every RK4 stage from that stage's velocity.

Gust: w_g = A / 2 (1 - cos(2 pi (t - t_0) / d)) for t_0 <= t <= t_0 + d (``gust_amplitude``,
``gust_start``, ``gust_duration``).

Turbulence (``turbulence = "dryden"``): the Dryden form of MIL-F-8785C / MIL-HDBK-1797 at low
altitude (h < 1000 ft), from the altitude h (``dryden_altitude``, ft = m / 0.3048) and the wind
speed at 20 ft (6 m, ``dryden_wind6``, W20): L_w = h, L_u = L_v = h / (0.177 + 0.000823 h)^1.2 (ft);
sigma_w = 0.1 W20, sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4. The frozen field is
carried past the hovering vehicle by the mean wind, V = W20 (Taylor's hypothesis; at least
0.5 m/s). The spectra are those of the shaping filters
H_u = sqrt(2 L_u / (pi V)) / (1 + s L_u / V),  H_v,w = sqrt(L / (pi V)) (1 + sqrt(3) s L / V) / (1 + s L / V)^2,
so that Phi_u(omega) = sigma_u^2 2 L_u / (pi V) / (1 + (L_u omega / V)^2) with the integral of Phi over
omega in [0, inf) equal to sigma_u^2. The filters are discretised exactly: the state advances by
e^(A h) and a Gaussian increment with the exact covariance of integrated white noise over h (Van
Loan), its deviates counter-based from (``disturbance.seed``, step, channel) as in vtolftc.model.sensors.
u blows along the mean wind's heading ``dryden_heading`` (from +x towards +y), v across it, w up.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import cholesky, expm, solve_discrete_lyapunov

from .._jit import allocating, leaf
from ..base import elementary
from ..base import records as L
from .sensors import gauss

FT = 0.3048
CHANNEL0 = 1000  # the turbulence's noise channels start here (the sensors use 0-11)
V_MIN = 0.5  # [m/s] the least speed that carries the frozen field past the vehicle


def dryden_parameters(altitude_m: float, wind6: float) -> dict[str, float]:
    """Scale lengths [m] and intensities [m/s] of the low-altitude Dryden model."""
    h = max(altitude_m / FT, 10.0)  # the model is written for h >= 10 ft
    k = 0.177 + 0.000823 * h
    lw, luv = h, h / k**1.2
    sw = 0.1 * wind6
    suv = sw / k**0.4
    return {"L_u": luv * FT, "L_v": luv * FT, "L_w": lw * FT, "sigma_u": suv, "sigma_v": suv, "sigma_w": sw}


def _shaping(L_: float, V: float, first: bool):
    """(A, B, C) of the unit-intensity shaping filter of one axis (before its sigma)."""
    T = L_ / V
    if first:  # sqrt(2 L / (pi V)) / (1 + T s)
        g = math.sqrt(2.0 * L_ / (math.pi * V))
        return np.array([[-1.0 / T]]), np.array([[1.0]]), np.array([[g / T]])
    g = math.sqrt(L_ / (math.pi * V))  # g (1 + sqrt(3) T s) / (1 + T s)^2, controllable canonical form
    A = np.array([[0.0, 1.0], [-1.0 / T**2, -2.0 / T]])
    B = np.array([[0.0], [1.0]])
    C = np.array([[g / T**2, g * math.sqrt(3.0) * T / T**2]])
    return A, B, C


def discretise(A, B, h: float):
    """Exact discretisation of x' = A x + B n (n white, unit intensity): (Ad, chol(Qd))."""
    n = A.shape[0]
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n] = -A
    M[:n, n:] = B @ B.T
    M[n:, n:] = A.T
    E = expm(M * h)  # Van Loan
    ad = E[n:, n:].T
    qd = ad @ E[:n, n:]
    qd = 0.5 * (qd + qd.T)
    return ad, cholesky(qd, lower=True)


def pack_wind(d, vehicle, sim_dt: float, out: np.ndarray) -> None:
    """The wind of ``[disturbance]`` and the drag of ``[vehicle]`` into the simulation record ``out``."""
    out[L.SIM_WIND_ON] = 1.0 if (vehicle.drag_linear > 0.0 or vehicle.drag_area > 0.0) else 0.0
    out[L.SIM_DRAG_LIN] = vehicle.drag_linear
    out[L.SIM_DRAG_QUAD] = 0.5 * 1.225 * vehicle.drag_area
    out[L.SIM_WIND : L.SIM_WIND + 3] = d.wind
    out[L.SIM_GUST : L.SIM_GUST + 3] = d.gust_amplitude
    out[L.SIM_GUST_T0] = d.gust_start
    out[L.SIM_GUST_D] = d.gust_duration
    out[L.SIM_TURB_SEED] = d.seed
    if d.turbulence != "dryden":
        return
    p = dryden_parameters(d.dryden_altitude, d.dryden_wind6)
    V = max(d.dryden_wind6, V_MIN)
    ad = np.zeros((5, 5))
    lq = np.zeros((5, 5))
    c = np.zeros((3, 5))
    at = 0
    for axis, (key, first) in enumerate((("u", True), ("v", False), ("w", False))):
        A, B, C = _shaping(p[f"L_{key}"], V, first)
        k = A.shape[0]
        a_d, l_d = discretise(A, B, sim_dt)
        # the output's stationary variance under the discrete process, scaled to exactly sigma^2
        P = solve_discrete_lyapunov(a_d, l_d @ l_d.T)
        var = float((C @ P @ C.T)[0, 0])
        ad[at : at + k, at : at + k] = a_d
        lq[at : at + k, at : at + k] = l_d
        c[axis, at : at + k] = C[0] * (p[f"sigma_{key}"] / math.sqrt(var) if var > 0 else 0.0)
        at += k
    out[L.SIM_TURB_ON] = 1.0
    out[L.SIM_TURB_AD : L.SIM_TURB_AD + 25] = ad.ravel()
    out[L.SIM_TURB_LQ : L.SIM_TURB_LQ + 25] = lq.ravel()
    out[L.SIM_TURB_C : L.SIM_TURB_C + 15] = c.ravel()
    out[L.SIM_TURB_HEADING] = d.dryden_heading


@leaf
def turbulence_advance(sim, state, k, work):
    """The turbulence state (5,) one integration step on, with step k's deviates (in place)."""
    seed = sim[L.SIM_TURB_SEED]
    for i in range(5):
        work[i] = gauss(seed, k, CHANNEL0 + i)
    for i in range(5):
        acc = 0.0
        for j in range(5):
            acc += sim[L.SIM_TURB_AD + 5 * i + j] * state[j] + sim[L.SIM_TURB_LQ + 5 * i + j] * work[j]
        work[5 + i] = acc
    for i in range(5):
        state[i] = work[5 + i]


@leaf
def wind_velocity(sim, state, t, out):
    """The air's velocity (earth frame, 3) at time t: steady + gust + turbulence (held over the step)."""
    for i in range(3):
        out[i] = sim[L.SIM_WIND + i]
    t0, dur = sim[L.SIM_GUST_T0], sim[L.SIM_GUST_D]
    if dur > 0.0 and t0 <= t <= t0 + dur:
        f = 0.5 * (1.0 - elementary.cos(2.0 * math.pi * (t - t0) / dur))
        for i in range(3):
            out[i] += sim[L.SIM_GUST + i] * f
    if sim[L.SIM_TURB_ON] != 0.0:
        u = 0.0
        v = 0.0
        w = 0.0
        for j in range(5):
            u += sim[L.SIM_TURB_C + j] * state[j]
            v += sim[L.SIM_TURB_C + 5 + j] * state[j]
            w += sim[L.SIM_TURB_C + 10 + j] * state[j]
        heading = elementary.angle(sim[L.SIM_TURB_HEADING])  # any number of turns
        ch = elementary.cos(heading)
        sh = elementary.sin(heading)
        out[0] += ch * u - sh * v
        out[1] += sh * u + ch * v
        out[2] += w


@leaf
def drag_force(sim, v, air, out):
    """F = -c_lin (v - w) - q |v - w| (v - w) into ``out`` (3,) (added to what is there)."""
    r0, r1, r2 = v[0] - air[0], v[1] - air[1], v[2] - air[2]
    n = math.sqrt(r0 * r0 + r1 * r1 + r2 * r2)
    k = sim[L.SIM_DRAG_LIN] + sim[L.SIM_DRAG_QUAD] * n
    out[0] -= k * r0
    out[1] -= k * r1
    out[2] -= k * r2


@allocating
def _record(sim, n, out):
    state = np.zeros(5)
    work = np.empty(10)
    air = np.empty(3)
    for k in range(n):
        wind_velocity(sim, state, 0.0, air)
        for i in range(3):
            out[k, i] = air[i]
        turbulence_advance(sim, state, k, work)


def turbulence_record(disturbance, dt: float, n: int) -> np.ndarray:
    """``n`` samples (n, 3) of the air's velocity the loop would see every ``dt`` (earth frame; no gust),
    from a zero turbulence state: what the simulator generates, for checks and plots."""
    from types import SimpleNamespace

    sim = np.zeros(L.N_SIM)
    pack_wind(disturbance, SimpleNamespace(drag_linear=1.0, drag_area=0.0), dt, sim)  # any drag: the wind is on
    out = np.empty((n, 3))
    _record(sim, n, out)
    return out
