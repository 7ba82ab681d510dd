"""Controllability of a multirotor at hover after rotor losses: the available control authority index.

With rotor thrusts f_j in [f_min, f_max] the wrenches [T, tau_x, tau_y, tau_z] the vehicle can make
form the zonotope Omega = {B f} (B the effectiveness matrix, ``vtolftc.model.airframe``). Du, Quan,
Yang and Cai ("Controllability analysis for multirotor helicopter rotor degradation and failure",
J. Guidance, Control, and Dynamics 38(5), 2015) measure how controllable the vehicle is at hover by
the available control authority index (ACAI): the distance from the hover wrench G = [m g, 0, 0, 0]
to the boundary of Omega, positive when G is inside (the radius of the ball of wrenches about G
the rotors can still make), 0 on the boundary, minus the distance when outside. Hover is
controllable (in the sense of their paper: the linearised system with its input constraints)
exactly when the ACAI is positive.

The facets of a zonotope in R^4 are spanned by 3 of its generators b_j (columns of B): for each
3 columns of rank 3, with xi their unit normal, the two parallel facets lie at

    xi . F_c +- r sum_j abs(xi . b_j),     F_c = (f_min + f_max) / 2 sum_j b_j,  r = (f_max - f_min) / 2,

so the signed distance of G to the pair is r sum_j abs(xi . b_j) - abs(xi . (G - F_c)), and the ACAI is
its minimum over all such triples (Du et al.'s algorithm). A rotor lost counts as a column
removed (it makes 0 whatever it is commanded). The distance is in the units of the wrench, N and
N m mixed, as theirs.

The same index in R^3 (thrust and roll/pitch only: the rows [T, tau_x, tau_y], facets from pairs)
says whether the vehicle can hold its thrust and attitude tilt if it gives up yaw (lets it spin):
the verdicts are "controllable" (ACAI > 0), "controllable only if yaw is given up" (ACAI <= 0 <
ACAI_3) and "not controllable".
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from ..model import airframe

TOL = 1e-9  # relative to the hover wrench's scale: |ACAI| below it counts as 0 (G on the boundary)

CONTROLLABLE = "controllable"
YAW_GIVEN_UP = "controllable only if yaw is given up"
NOT_CONTROLLABLE = "not controllable"


def _normal(cols: np.ndarray) -> np.ndarray | None:
    """The unit normal of the span of ``cols`` (d, d-1), or None where they have rank < d - 1."""
    d = cols.shape[0]
    u, s, _ = np.linalg.svd(cols, full_matrices=True)
    if s[-1] <= 1e-12 * max(s[0], 1e-300):
        return None
    return u[:, d - 1]


def acai(B: np.ndarray, f_min: float, f_max: float, g: np.ndarray) -> float:
    """The available control authority index of the wrench ``g`` (d,) for the generators ``B`` (d, n)
    over [f_min, f_max]^n (module doc); d = 4 (the full wrench) or 3 (thrust and roll/pitch)."""
    d, n = B.shape
    r = 0.5 * (f_max - f_min)
    fc = 0.5 * (f_min + f_max) * B.sum(axis=1)
    best = np.inf
    normals = []
    if np.linalg.matrix_rank(B, tol=1e-12 * max(np.abs(B).max(), 1e-300)) < d:
        # a flat zonotope: the normals of its own span bound it (half-width 0 in those directions)
        u, s, _ = np.linalg.svd(B, full_matrices=True)
        k = int(np.sum(s > 1e-12 * s[0])) if s.size else 0
        normals += [u[:, i] for i in range(k, d)]
    for idx in itertools.combinations(range(n), d - 1):
        xi = _normal(B[:, idx])
        if xi is not None:
            normals.append(xi)
    for xi in normals:
        proj = xi @ B
        best = min(best, r * float(np.abs(proj).sum()) - abs(float(xi @ (g - fc))))
    return float(best)


@dataclass(frozen=True)
class Loss:
    """The controllability at hover with the rotors ``lost`` (1-based numbers; () for none)."""

    lost: tuple[int, ...]
    acai: float  # full wrench [T, tau_x, tau_y, tau_z]
    acai_no_yaw: float  # [T, tau_x, tau_y]
    verdict: str

    def as_dict(self) -> dict:
        return {"lost": list(self.lost), "acai": self.acai, "acai_without_yaw": self.acai_no_yaw,
                "verdict": self.verdict}  # fmt: skip


def _verdict(a4: float, a3: float, scale: float) -> str:
    if a4 > TOL * scale:
        return CONTROLLABLE
    if a3 > TOL * scale:
        return YAW_GIVEN_UP
    return NOT_CONTROLLABLE


def losses(vehicle, f_min: float, f_max: float, pairs: bool | None = None) -> list[Loss]:
    """The controllability at hover with all rotors, after each single loss and (``pairs``; default:
    for 6 rotors or more) after each pair of losses."""
    B = airframe.effectiveness(vehicle)
    n = B.shape[1]
    mg = vehicle.mass * vehicle.gravity
    g = np.array([mg, 0.0, 0.0, 0.0])
    if pairs is None:
        pairs = n >= 6
    cases: list[tuple[int, ...]] = [()] + [(j,) for j in range(n)]
    if pairs:
        cases += list(itertools.combinations(range(n), 2))
    out = []
    for lost in cases:
        keep = [j for j in range(n) if j not in lost]
        a4 = acai(B[:, keep], f_min, f_max, g)
        a3 = acai(B[:3, keep], f_min, f_max, g[:3])
        clean = lambda a: 0.0 if abs(a) <= TOL * mg else a  # noqa: E731 - on the boundary, as rounding leaves it
        out.append(Loss(tuple(j + 1 for j in lost), clean(a4), clean(a3), _verdict(a4, a3, mg)))
    return out


def of_scenario(scn) -> list[Loss] | None:
    """``losses`` of the scenario's airframe and rotor limits, or None without a rotor stage (no limits)."""
    a = scn.actuators
    if a.model != "rotors":
        return None
    return losses(scn.vehicle, a.f_min, a.f_max(scn.vehicle))


def lines(scn, table: list[Loss]) -> list[str]:
    """The table in words, one line per case."""
    v = scn.vehicle
    n = v.n_rotors
    head = (f"controllability at hover of the {n}-rotor airframe ({v.layout}, spin "
            f"{''.join('P' if s > 0 else 'N' for s in airframe.spins(v))}), rotors in "
            f"[{scn.actuators.f_min:g}, {scn.actuators.f_max(v):.4g}] N; ACAI (Du et al. 2015) of "
            f"[T, tau] and of [T, tau_x, tau_y], N / N m:")  # fmt: skip
    out = [head]
    if airframe.tilted(v):
        fx, fy = airframe.lateral_force_at_hover(v)
        out.append(f"  tilted rotors: a body-x/y force of [{fx:.4g}, {fy:.4g}] N at hover (equal thrusts); the plant "
                   "applies it, the laws meet it as a disturbance")  # fmt: skip
    for c in table:
        what = "all rotors" if not c.lost else "rotor " + " and ".join(str(j) for j in c.lost) + " lost"
        out.append(f"  {what:<24} ACAI {c.acai:>9.4g}   without yaw {c.acai_no_yaw:>9.4g}   {c.verdict}")
    own = scenario_loss(scn, table)
    if own is not None and n > 4:  # a quadrotor's is the relaxed-hover section's
        out.append(f"  this scenario loses rotor {' and '.join(str(j) for j in own.lost)}: {own.verdict}; "
                   + AFTER[_kind(own)])  # fmt: skip
    return out


# what was measured to follow each kind of loss (docs/multirotors.md, the multirotor-map campaign)
AFTER = {
    "keeps yaw": "yaw can be kept on the rotors left",
    "on the boundary": ("ACAI = 0, no margin for a yaw torque in one sense: yaw drifts (in multirotor-map rftc and "
                        "pid held their position so, the other laws mostly not; docs/multirotors.md)"),
    "spins up": ("ACAI < 0, a yaw torque remains that no allocation cancels: the vehicle spins up in yaw, and "
                 "none of multirotor-map's laws held its position after such a loss (docs/multirotors.md)"),
    "lost": "no allocation holds its thrust and tilt",
}


def _kind(loss: Loss) -> str:
    if loss.verdict == CONTROLLABLE:
        return "keeps yaw"
    if loss.verdict == YAW_GIVEN_UP:
        return "on the boundary" if loss.acai == 0.0 else "spins up"
    return "lost"


def scenario_loss(scn, table: list[Loss]) -> Loss | None:
    """The row of ``table`` for the rotors the scenario loses (``faults.rotor_mode`` "lost"), None if it loses
    none or more than the table has (one, or two for six rotors or more)."""
    lost = tuple(j + 1 for j, m in enumerate(scn.faults.rotor_mode) if m == "lost")
    return next((c for c in table if lost and c.lost == lost), None)


__all__ = [
    "acai", "losses", "of_scenario", "lines", "scenario_loss", "Loss", "CONTROLLABLE", "YAW_GIVEN_UP", "NOT_CONTROLLABLE",
]  # fmt: skip
