"""The paper's conditions, evaluated for a scenario as configured (``vtolftc check``).

* Assumption 1 (16): eps_bar in [0, sqrt(3)/3), eps_bar_tau in [0, 1), and the scenario's
  own loss-of-efficiency signals below them over the horizon.
* Assumption 2 (17): |rho_p,i| <= bar rho_p,i and |rho_a,i| <= bar rho_a,i for the scenario's
  own biases and disturbances over the horizon, with rho_p = (T_d R e3 + d_f)/m and
  rho_a = tau_d + d_tau; |(R e3)_i| <= 1 gives the bound (sup|T_d| + sup|d_f,i|)/m.
* Proposition 2: both parts of (24) and the gain bound (25) with its right-hand side.
* Proposition 3: the initial pitch condition (29) at t = 0, with theta_c(0) from (21).
* The discrete-time limit of the attitude loop: the largest control period for which the
  linearised, zero-order-held attitude error loop of (28) is stable (see ``attitude_period_limit``).

Every line says the condition, its numbers, whether it holds, and what it means.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace

import numpy as np
from scipy.linalg import expm

from ..base import records as L
from ..base.expressions import parse_terms
from ..control.rftc import effective_k_a
from ..model.references import reference_bounds
from ..scenario.config import Scenario
from ..sim.packing import build_bank, pack_reference
from ..sim.run import control_at

SQRT3 = math.sqrt(3.0)
GRID = 20001


@dataclass(frozen=True)
class Condition:
    """One condition: its verdict, its numbers in words (every relation written as it is: a failing
    ``a < b`` reads ``a >= b``) and as numbers (``values``: name -> float or list, for JSON)."""

    name: str
    holds: bool | None  # None: cannot be evaluated
    numbers: str
    meaning: str
    values: dict = field(default_factory=dict)
    sufficient: bool = False  # a sufficient condition of the paper's proofs: failing it does not mean the run fails

    def __post_init__(self):
        if self.holds is not None:
            object.__setattr__(self, "holds", bool(self.holds))
        object.__setattr__(self, "values", {k: _plain(v) for k, v in self.values.items()})

    def line(self) -> str:
        verdict = {True: "holds", False: "FAILS", None: "n/a"}[self.holds]
        return f"{self.name:<34} {verdict:<6} {self.numbers}\n{'':<41}{self.meaning}" + (
            f"\n{'':<41}{SUFFICIENT}" if self.sufficient and self.holds is False else ""
        )


SUFFICIENT = ("sufficient, not necessary: the proof needs it, a flight may not (vtolftc run or compare shows "
              "whether this one recovers)")  # fmt: skip


def varsigma(eps_bar: float) -> float:
    """The constant of (24)-(25): eps_bar / sqrt(2 eps_bar^2 - 2 sqrt(3) eps_bar + 1); NaN if undefined."""
    rad = 2.0 * eps_bar**2 - 2.0 * SQRT3 * eps_bar + 1.0
    return eps_bar / math.sqrt(rad) if rad > 0.0 else float("nan")


def attitude_period_limit(
    j_axis: float, k_a: float, c: float, gain: float = 1.0, lag: float = 0.0, kappa: float = 0.0
) -> float:
    """Largest control period h for which the held attitude loop of one axis is stable.

    Near the manifold, with Theta ~ I and the feed-forward terms of (28a) cancelling, one axis
    of the attitude error obeys e'' = w, with the angular acceleration w the command
    u = -gain (c e' + r (e' + c e)), r = k_a / J, held over h (gain = 1 for (28a) alone,
    1/(1 - eps_bar_tau) when (28b) saturates and multiplies (28a)), reaching the body through a
    first-order rotor lag w' = (u - w) / lag when ``lag`` > 0. With ``kappa`` > 0 the robust
    terms (28b)-(28c) add at most kappa / (h + lag) each to r (their boundary layer,
    ``controller.kappa_a``). The sampled loop is discretised exactly (zero-order hold) and is
    stable while its spectral radius is < 1; the limit is found by bisection.
    """

    def radius(h: float) -> float:
        r = gain * (k_a / j_axis + (2.0 * kappa / (h + lag) if kappa > 0.0 else 0.0))
        k = np.array([r * c, gain * c + r])  # u = -(k0 e + k1 e')
        if lag > 0.0:
            a = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, -1.0 / lag]])
            b = np.array([0.0, 0.0, 1.0 / lag])
        else:
            a = np.array([[0.0, 1.0], [0.0, 0.0]])
            b = np.array([0.0, 1.0])
        n = a.shape[0]
        big = np.zeros((n + 1, n + 1))
        big[:n, :n] = a * h
        big[:n, n] = b * h
        e = expm(big)
        ad, bd = e[:n, :n], e[:n, n]
        kfull = np.zeros(n)
        kfull[:2] = k
        return float(np.max(np.abs(np.linalg.eigvals(ad - np.outer(bd, kfull)))))

    lo, hi = 0.0, 1.0
    while radius(hi) < 1.0 and hi < 1e3:
        hi *= 2.0
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if mid > 0.0 and radius(mid) < 1.0:
            lo = mid
        else:
            hi = mid
    return lo


@dataclass(frozen=True)
class Signals:
    """The scenario's fault and disturbance channels sampled over the horizon (``GRID`` times), and
    the wrench-level faults its rotor faults give at hover (``rotor_wrench``)."""

    times: np.ndarray
    values: np.ndarray  # (GRID, N_CH), channels ``CH_*``
    after: np.ndarray  # times at or after the first fault onset
    rotor: RotorWrench | None = None  # None: no rotor fault acts

    @classmethod
    def of(cls, scn: Scenario) -> Signals:
        times = np.linspace(0.0, scn.sim.t_final, GRID)
        values = build_bank(scn).evaluate(times)
        return cls(times, values, times >= scn.faults.first_onset(), rotor_wrench(scn, times, values))


@dataclass(frozen=True)
class RotorWrench:
    """What rotor faults (13)-(14) are at the wrench level, at hover: every rotor commanded
    f_h = m g / n, the effectiveness matrix B (the mixer (12) for the quadrotors) maps the lost and added thrusts to
    T_bar = (1 - eps_w) T_n + T_d,w and a torque tau_w that does not scale with tau_n (Remark 1:
    rho_tau has the term C (f_1,n + f_3,n), present at tau_n = 0), which adds to rho_a.

    A lost rotor counts as eps_j = 1, one stuck at s as eps_j = 1 - s / f_h (a rotor held in place
    counts as unfaulted at hover). Away from hover the shares differ: these are the hover values."""

    eps: np.ndarray  # (GRID,) eps_w(t) = sum_j eps_j f_h / (m g)
    thrust_bias: np.ndarray  # (GRID,) T_d,w(t) = sum_j f_j,d [N]
    torque: np.ndarray  # (GRID, 3) tau_w(t) = torque rows of B applied to (-eps_j f_h + f_j,d) [N m]


def rotor_wrench(scn: Scenario, times: np.ndarray, values: np.ndarray) -> RotorWrench | None:
    """The wrench-level faults of the scenario's rotor faults at hover (``RotorWrench``), or None."""
    from ..model.airframe import effectiveness

    f, v = scn.faults, scn.model_vehicle()
    n = scn.vehicle.n_rotors
    acting = [j for j in range(n) if f.rotor_mode[j] != "ok" or parse_terms(f.rotor_eps[j], "faults")
              or parse_terms(f.rotor_bias[j], "faults")]  # fmt: skip
    if not acting:
        return None
    f_h = v.mass * v.gravity / n
    eps = values[:, L.CH_ROTOR_EPS : L.CH_ROTOR_EPS + n].copy()
    bias = values[:, L.CH_ROTOR_BIAS : L.CH_ROTOR_BIAS + n].copy()
    onsets = f.rotor_onsets()
    for j, mode in enumerate(f.rotor_mode):
        on = times >= onsets[j]
        if mode == "lost":
            eps[on, j], bias[on, j] = 1.0, 0.0
        elif mode == "stuck":
            eps[on, j], bias[on, j] = 1.0 - f.rotor_stuck_value[j] / f_h, 0.0
        elif mode == "hold":
            eps[on, j], bias[on, j] = 0.0, 0.0
    lost = -eps * f_h + bias  # the thrust each rotor gives less (or more) than commanded at hover
    torque = lost @ effectiveness(scn.vehicle)[1:].T
    return RotorWrench(eps.sum(axis=1) * f_h / (v.mass * v.gravity), bias.sum(axis=1), torque)


def model_mismatch(scn: Scenario) -> list[Condition]:
    """A note, when the law's mass or inertia is not the plant's (the conditions use the law's)."""
    v, p = scn.model_vehicle(), scn.vehicle
    if v is p:
        return []
    dj = np.abs(v.J - p.J).max() / np.abs(p.J).max()
    return [
        Condition(
            "model mismatch",
            None,
            f"law's mass {v.mass:.4g} kg vs plant's {p.mass:.4g} kg ({100 * (v.mass / p.mass - 1):+.1f} %); "
            f"inertia off by {100 * dj:.1f} % of its largest entry",
            "the conditions below use the law's model; the error itself acts as a disturbance",
        )
    ]


def assumption_1(scn: Scenario, sig: Signals) -> list[Condition]:
    """Assumption 1 (16): the bounds in range and the scenario's losses of efficiency below them."""
    c = scn.controller
    after = sig.after
    eps = sig.values[:, L.CH_EPS] + (sig.rotor.eps if sig.rotor is not None else 0.0)
    eps_sup = float(eps[after].max()) if after.any() else 0.0
    epst_sup = float(sig.values[after, L.CH_EPS_TAU : L.CH_EPS_TAU + 3].max()) if after.any() else 0.0
    a, b = eps_sup < c.eps_bar, 0.0 <= c.eps_bar < SQRT3 / 3
    d, e = epst_sup < c.eps_bar_tau, 0.0 <= c.eps_bar_tau < 1.0
    what = "sup eps" if sig.rotor is None else "sup eps (with the rotor faults' eps_w at hover, (12)-(14))"
    values = {"sup_eps": eps_sup, "eps_bar": c.eps_bar, "eps_bar_max": SQRT3 / 3, "sup_eps_tau": epst_sup,
              "eps_bar_tau": c.eps_bar_tau, "eps_bar_tau_max": 1.0}  # fmt: skip
    if sig.rotor is not None:
        values["sup_eps_rotor_at_hover"] = float(sig.rotor.eps[after].max()) if after.any() else 0.0
    return [
        Condition(
            "Assumption 1 (16)",
            a and b and d and e,
            f"{what} = {eps_sup:.4g} {rel(a, '<')} eps_bar = {c.eps_bar:.4g} "
            f"({'in' if b else 'not in'} [0, sqrt(3)/3 = {SQRT3 / 3:.4f})); "
            f"sup eps_i = {epst_sup:.4g} {rel(d, '<')} eps_bar_tau = {c.eps_bar_tau:.4g} ({'in' if e else 'not in'} [0, 1))",
            "the scenario's loss of efficiency stays inside the bounds the law is built for",
            values,
        )
    ]


def rotor_faults(scn: Scenario, sig: Signals) -> list[Condition]:
    """A note, when rotor-level faults (13)-(14) act: what they are at the wrench level at hover."""
    w = sig.rotor
    if w is None:
        return []
    after = sig.after if sig.after.any() else np.ones_like(sig.after)
    return [
        Condition(
            "rotor faults at the wrench level",
            None,
            f"at hover (every rotor at m g / {scn.vehicle.n_rotors}), (12)-(14) give sup eps_w = {float(w.eps[after].max()):.4g}, "
            f"sup|T_d,w| = {float(np.abs(w.thrust_bias).max()):.4g} N and sup|tau_w| = {_v(np.abs(w.torque).max(axis=0))} N m",
            "Assumption 1 takes eps_w into sup eps, Assumption 2 takes T_d,w into rho_p and tau_w into rho_a "
            "(Remark 1: the loss of a rotor's thrust is also a torque, at tau_n = 0); away from hover the shares differ",
            {"sup_eps_w": float(w.eps[after].max()), "sup_thrust_bias_w": float(np.abs(w.thrust_bias).max()),
             "sup_torque_w": np.abs(w.torque).max(axis=0)},  # fmt: skip
        )
    ]


def assumption_2(scn: Scenario, sig: Signals) -> list[Condition]:
    """Assumption 2 (17): the biases and disturbances within bar rho_p and bar rho_a."""
    c, m = scn.controller, scn.model_vehicle().mass
    s = sig.values
    w = sig.rotor
    td_sup = float(np.abs(s[:, L.CH_T_D] + (w.thrust_bias if w is not None else 0.0)).max())
    df_sup = np.abs(s[:, L.CH_D_F : L.CH_D_F + 3]).max(axis=0)
    rho_p_sup = (td_sup + df_sup) / m
    tau = s[:, L.CH_TAU_D : L.CH_TAU_D + 3] + s[:, L.CH_D_TAU : L.CH_D_TAU + 3] + (w.torque if w is not None else 0.0)
    rho_a_sup = np.abs(tau).max(axis=0)
    rp, ra = np.array(c.rho_p), np.array(c.rho_a)
    p_ok, a_ok = bool(np.all(rho_p_sup <= rp)), bool(np.all(rho_a_sup <= ra))
    return [
        Condition(
            "Assumption 2 (17), rho_p",
            p_ok,
            f"sup|rho_p| <= {_v(rho_p_sup)} <= bar rho_p = {_v(rp)}" if p_ok else
            f"the bound on sup|rho_p|, {_v(rho_p_sup)}, exceeds bar rho_p = {_v(rp)} on axis {_over(rho_p_sup, rp)}",
            "the thrust bias and the disturbance force are inside the bound the force command (23c) offsets",
            {"sup_rho_p_bound": rho_p_sup, "bar_rho_p": rp},
        ),
        Condition(
            "Assumption 2 (17), rho_a",
            a_ok,
            f"sup|rho_a| = {_v(rho_a_sup)} <= bar rho_a = {_v(ra)}" if a_ok else
            f"sup|rho_a| = {_v(rho_a_sup)} exceeds bar rho_a = {_v(ra)} on axis {_over(rho_a_sup, ra)}",
            "the torque bias and the disturbance torque are inside the bound the torque (28c) offsets",
            {"sup_rho_a": rho_a_sup, "bar_rho_a": ra},
        ),
    ]


def proposition_2(scn: Scenario) -> list[Condition]:
    """Proposition 2: both parts of (24) and the gain bound (25)."""
    c, g = scn.controller, scn.model_vehicle().gravity
    bounds = reference_bounds(pack_reference(scn.reference))
    axy, az = bounds["acc_xy_sup"], bounds["acc_z_sup"]
    nrho = float(np.linalg.norm(np.array(c.rho_p)))
    lim24 = (SQRT3 - 1.0) / 2.0
    out = [
        Condition(
            "(24) first part",
            c.eps_bar < lim24,
            f"eps_bar = {c.eps_bar:.4g} {rel(c.eps_bar < lim24, '<')} (sqrt(3) - 1)/2 = {lim24:.4f}",
            "needed for varsigma of (24)-(25) to exist; without it Proposition 2 gives no k_p",
            {"eps_bar": c.eps_bar, "limit": lim24},
        )
    ]
    vs = varsigma(c.eps_bar)
    if math.isnan(vs):
        return out + [
            Condition(
                "(24) second part",
                False,
                f"varsigma undefined: 2 eps_bar^2 - 2 sqrt(3) eps_bar + 1 = "
                f"{2 * c.eps_bar**2 - 2 * SQRT3 * c.eps_bar + 1:.4g} <= 0",
                "Proposition 2 cannot guarantee u_c,z > 0, so (21) may be fed u_c,z <= 0",
                {"radicand": 2 * c.eps_bar**2 - 2 * SQRT3 * c.eps_bar + 1},
            ),
            Condition(
                "(25) gain bound",
                False,
                f"k_p = {c.k_p:.4g}; no bound exists (varsigma undefined)",
                "no k_p is guaranteed to keep u_c,z > 0",
                {"k_p": c.k_p},
            ),
        ]
    lhs = vs * axy + az + (1.0 + vs) * nrho
    rhs = (g - az - vs * axy - (1.0 + vs) * nrho) / (2.0 + 2.0 * math.sqrt(2.0) * vs)
    return out + [
        Condition(
            "(24) second part",
            lhs < g,
            f"varsigma sup|p_r,xy''| + sup|p_r,z''| + (1 + varsigma)|bar rho_p| = {lhs:.4g} {rel(lhs < g, '<')} "
            f"g = {g:.4g} (varsigma = {vs:.4g})",
            "gravity must outweigh the reference acceleration and the bias bound for u_c,z > 0 to be guaranteed",
            {"lhs": lhs, "g": g, "varsigma": vs},
        ),
        Condition(
            "(25) gain bound",
            c.k_p < rhs,
            f"k_p = {c.k_p:.4g} {rel(c.k_p < rhs, '<')} the bound {rhs:.4g} of (25)",
            "with k_p below this bound u_c,z > 0 for every state (Proposition 2)",
            {"k_p": c.k_p, "bound": rhs},
        ),
    ]


def initial_pitch_bounds(theta_c0: float) -> tuple[float, float]:
    """The open interval (29) puts theta(0) in, for the pitch command theta_c(0) of (21)."""
    return -math.pi / 2 + max(0.0, 2.0 * theta_c0), math.pi / 2 + min(0.0, 2.0 * theta_c0)


def initial_pitch(scn: Scenario) -> list[Condition]:
    """Proposition 3: the initial pitch condition (29) at t = 0, theta_c(0) from (21)."""
    th_c0 = float(control_at(scn, 0.0)[L.CO_GC + 1])
    th0 = scn.initial.euler[1]
    lo, hi = initial_pitch_bounds(th_c0)
    return [
        Condition(
            "(29) initial pitch",
            lo < th0 < hi,
            f"theta(0) = {th0:.4f} {'inside' if lo < th0 < hi else 'outside'} ({lo:.4f}, {hi:.4f}) "
            f"(theta_c(0) = {th_c0:.4f} from (21))",
            "theta(0) inside the barrier |theta_e(0)| < k_theta(0); otherwise Gamma_1 of (26) has no meaning at t = 0",
            {"theta_0": th0, "lower": lo, "upper": hi, "theta_c_0": th_c0},
        )
    ]


def attitude_period(scn: Scenario) -> list[Condition]:
    """The discrete-time limit of the attitude loop (``attitude_period_limit``) against control_dt."""
    c, v = scn.controller, scn.model_vehicle()
    jd = np.diag(v.J)
    k_a = effective_k_a(c, v)
    lag = scn.actuators.time_constant if scn.actuators.model == "rotors" else 0.0
    cs = (c.c_a, c.c_a * (1.0 + 1.0 / (math.pi / 2) ** 2), c.c_a)  # pitch: Gamma_1 at theta_c = theta_e = 0
    h = scn.sim.control_dt
    if c.kappa_a > 0.0:
        lim = min(attitude_period_limit(jd[i], k_a, cs[i], lag=lag, kappa=c.kappa_a) for i in range(3))
        holds = h < lim
        numbers = (
            f"control_dt = {h:.3g} s {rel(holds, '<')} the limit {lim:.3g} s with (28a) and the robust terms at their "
            f"largest slope (kappa_a = {c.kappa_a:g}, rotor lag {lag:g} s)"
        )
        values = {"control_dt": h, "limit": lim}
    else:
        nominal = min(attitude_period_limit(jd[i], k_a, cs[i], lag=lag) for i in range(3))
        gain = 1.0 / (1.0 - c.eps_bar_tau)
        robust = min(attitude_period_limit(jd[i], k_a, cs[i], gain, lag=lag) for i in range(3))
        holds = h < robust
        numbers = (
            f"control_dt = {h:.3g} s {rel(holds, '<')} the limit {robust:.3g} s when (28b) saturates "
            f"(gain 1/(1 - eps_bar_tau) = {gain:.3g}; {nominal:.3g} s for (28a) alone)"
            + (f", rotor lag {lag:g} s" if lag else "")
            + "; the tanh terms of (28b)-(28c) become sign functions as eta -> 0 and have no linear limit"
        )
        values = {"control_dt": h, "limit": robust, "limit_28a_alone": nominal}
    return [
        Condition(
            "attitude loop control period",
            holds,
            numbers,
            "above this period the linearised, sampled attitude loop is unstable (necessary, not sufficient: "
            "the position loop, the command filter and saturation are not in this model)",
            values,
        )
    ]


def evaluate(scn: Scenario) -> list[Condition]:
    """Every condition for ``scn`` (flown by the controller section as it stands), in the paper's order;
    each written in the vehicle the law knows (``Scenario.model_vehicle``)."""
    sig = Signals.of(scn)
    conds = (
        model_mismatch(scn)
        + assumption_1(scn, sig)
        + rotor_faults(scn, sig)
        + assumption_2(scn, sig)
        + proposition_2(scn)
        + initial_pitch(scn)
        + attitude_period(scn)
    )
    # the assumptions and Propositions 2-3 are what the paper's proofs need: sufficient, not necessary
    return [replace(c, sufficient=True) if c.name.startswith(SUFFICIENT_CONDITIONS) else c for c in conds]


SUFFICIENT_CONDITIONS = ("Assumption", "(24)", "(25)", "(29)")


def _v(x) -> str:
    return "[" + ", ".join(f"{float(a):.4g}" for a in x) + "]"


def _over(value, bound) -> str:
    return ", ".join("xyz"[i] for i in range(3) if value[i] > bound[i])


_NEGATION = {"<": ">=", "<=": ">", ">": "<=", ">=": "<"}


def rel(holds: bool, op: str) -> str:
    """The relation as it is: ``op`` where it holds, its negation where it does not."""
    return op if holds else _NEGATION[op]


def _plain(v):
    if isinstance(v, np.ndarray):
        return [float(x) for x in v]
    if isinstance(v, (list, tuple)):
        return [float(x) for x in v]
    if isinstance(v, (bool, str)) or v is None:
        return v
    return float(v)


def as_dicts(conds: list[Condition]) -> list[dict]:
    return [asdict(c) for c in conds]
