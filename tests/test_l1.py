"""The L1 adaptive augmentation of SE(3) (``control/l1.py``): its equations against a plain-NumPy
twin, its actuator feedback, the rule for its filters, and what it buys under a rotor loss."""

import math

import numpy as np
import pytest
from scipy.linalg import expm

from vtolftc import Controller, ExitStatus, load_scenario, simulate
from vtolftc.control import l1
from vtolftc.model.rotation import rotation_of


def _quat_to_r(q):
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


class L1Twin:
    """The L1 part written from the paper's matrices: B, B_perp, Phi = A_s^-1 (e^{A_s T_s} - I),
    sigma^ = -[B B_perp]^-1 Phi^-1 e^{A_s T_s} z~, first-order C(s), Euler predictor."""

    def __init__(self, m, g, j, ts, lam_v, lam_w, wf, wm):
        self.m, self.g, self.j, self.ts = m, g, np.asarray(j), ts
        self.a_s = -np.diag([lam_v] * 3 + [lam_w] * 3)
        e = expm(self.a_s * ts)
        self.phi_inv_mu = np.linalg.inv(np.linalg.inv(self.a_s) @ (e - np.eye(6))) @ e
        self.decay = np.array([math.exp(-wf * ts)] + [math.exp(-wm * ts)] * 3)
        self.zhat = None
        self.uad = np.zeros(4)

    def step(self, x, u_b):
        v, w = x[3:6], x[10:13]
        r = _quat_to_r(x[6:10])
        z = np.concatenate([v, w])
        if self.zhat is None:
            self.zhat = z.copy()
        jinv = np.linalg.inv(self.j)
        b = np.zeros((6, 4))
        b[0:3, 0] = r[:, 2] / self.m
        b[3:6, 1:4] = jinv
        b_perp = np.zeros((6, 2))
        b_perp[0:3, 0] = r[:, 0] / self.m
        b_perp[0:3, 1] = r[:, 1] / self.m
        zt = self.zhat - z
        sigma = -np.linalg.solve(np.hstack([b, b_perp]), self.phi_inv_mu @ zt)
        self.uad = self.decay * self.uad + (1 - self.decay) * (-sigma[:4])
        u = u_b + self.uad
        f = np.concatenate([[0.0, 0.0, -self.g], -jinv @ np.cross(w, self.j @ w)])
        self.zhat = self.zhat + self.ts * (f + b @ (u + sigma[:4]) + b_perp @ sigma[4:] + self.a_s @ zt)
        return u


def _near(x0, rng):
    """A state near ``x0``: position and velocity within decimetres, a tilt of a few degrees, rates."""
    x = x0.copy()
    x[0:6] += rng.normal(0, 0.2, 6)
    q = x[6:10] + rng.normal(0, 0.05, 4)
    x[6:10] = q / np.linalg.norm(q)
    x[10:13] += rng.normal(0, 0.3, 3)
    return x


@pytest.mark.parametrize("preset", ["paper-a", "hummingbird-fault"])
def test_the_compiled_law_equals_its_numpy_twin_step_by_step(preset):
    """Over 60 control steps on random states drifting near the initial one, l1's thrust and torque are se3's plus the
    twin's u_ad to 1e-12 (relative), on two airframes."""
    sets = ["controller.l1_cutoff_force=7", "controller.l1_cutoff_moment=15", "actuators.model='ideal'"]
    scn = load_scenario(preset, sets)  # ideal actuators: the hook has its own test below
    ctrl, base = Controller(scn, "l1"), Controller(scn, "se3")
    v = scn.vehicle
    twin = L1Twin(v.mass, v.gravity, v.J, ctrl.period, 5.0, 5.0, 7.0, 15.0)
    rng = np.random.default_rng(7)
    x = _near(ctrl.initial_state(), rng)
    for k in range(60):
        x = x + np.concatenate([rng.normal(0, 0.01, 6), np.zeros(4), rng.normal(0, 0.05, 3)])  # drift
        x[6:10] /= np.linalg.norm(x[6:10])
        t = k * ctrl.period
        ub = base.step(t, x)
        want = twin.step(x, np.concatenate([[ub.thrust], ub.torque]))
        got = ctrl.step(t, x)
        np.testing.assert_allclose(got.thrust, want[0], rtol=1e-12)
        np.testing.assert_allclose(got.torque, want[1:], rtol=1e-12, atol=1e-12 * np.abs(want[1:]).max())
    assert np.abs(twin.uad).max() > 1e-3  # the augmentation acted: the test compares something


@pytest.mark.parametrize("channel", ["torque", "thrust"])
def test_the_allocated_hook_takes_the_cut_back_from_the_predictor(channel):
    """With rotor limits, a first step that asks for more torque (or thrust) than the rotors can
    give: the predictor advances with what the rotors were commanded (u minus the cut), not with u."""
    scn = load_scenario("quad-rotor-fault")
    ctrl = Controller(scn, "l1")
    x = ctrl.initial_state()
    if channel == "torque":
        x[10:13] = [40.0, -30.0, 5.0]  # fast rates: the rate loop asks for a torque beyond the rotors'
    else:
        x[2] -= 30.0  # far below the reference and falling: a thrust beyond the four rotors' f_max
        x[5] = -10.0
    cmd = ctrl.step(0.0, x)
    cut = cmd.unallocated
    assert abs(cut[0]) > 0.1 if channel == "thrust" else np.abs(cut[1:]).max() > 0.1
    v = scn.vehicle
    r, j, h = _quat_to_r(x[6:10]), v.J, ctrl.period
    w = x[10:13]
    applied_f, applied_m = cmd.thrust - cut[0], cmd.torque - cut[1:]
    want_v = x[3:6] + h * (r[:, 2] * applied_f / v.mass - [0, 0, v.gravity])
    want_w = w + h * np.linalg.solve(j, applied_m - np.cross(w, j @ w))
    zhat = ctrl._cs[l1.CS_L1_ZHAT : l1.CS_L1_ZHAT + 6]
    np.testing.assert_allclose(zhat, np.concatenate([want_v, want_w]), rtol=1e-12, atol=1e-12)


def test_the_filter_cutoffs_stay_below_the_rotor_bandwidth():
    """0 means min(ceiling, 1 / (2 tau)); a value set is kept; ideal actuators get the ceilings."""
    slow = load_scenario("crazyflie-fault")  # 72 ms rotors
    tau = slow.actuators.time_constant
    assert l1.cutoffs(slow.controller, slow.actuators) == pytest.approx((1 / (2 * tau), 1 / (2 * tau)))
    fast = load_scenario("hummingbird-fault")  # 5 ms rotors: the ceilings
    assert l1.cutoffs(fast.controller, fast.actuators) == (l1.CUTOFF_FORCE, l1.CUTOFF_MOMENT)
    ideal = load_scenario("paper-a", ["controller.l1_cutoff_moment=3"])
    assert l1.cutoffs(ideal.controller, ideal.actuators) == (l1.CUTOFF_FORCE, 3.0)
    braking = load_scenario("quad-rotor-fault", ["actuators.time_constant_down=0.1"])  # 30 ms up, 100 ms down
    assert l1.cutoffs(braking.controller, braking.actuators) == pytest.approx((5.0, 5.0))  # 1 / (2 x 0.1 s)


def test_rotors_that_brake_slowly_do_not_make_l1_chatter_from_limit_to_limit():
    # quad-rotor-fault-noisy on rotors that spin down in 100 ms: cutoffs sized on the 30 ms spin-up drove
    # the rotor commands from f_min to f_max (standard deviation 1.3 N about a 2 N hover) until the vehicle
    # left the position limit; sized on the spin-down they hold it
    scn = load_scenario("quad-rotor-fault-noisy", ["actuators.time_constant_down=0.1", "sim.log_dt=0.001"])
    res = simulate(scn, "l1")
    cols = dict(res.columns())
    calm = (cols["t"] > 3.0) & (cols["t"] < scn.faults.onset)
    spread = np.mean([cols[f"rotor_cmd_{j}"][calm].std() for j in range(1, 5)])
    assert res.status.ok and spread < 0.7 and res.metrics()["pos_err_rms_settled"] < 0.1, spread


def test_the_adaptation_gain_is_phi_inverse_times_the_transition():
    for lam, ts in ((5.0, 1e-3), (0.5, 1e-2), (50.0, 1e-4)):
        a = np.array([[-lam]])
        e = expm(a * ts)
        want = (np.linalg.inv(np.linalg.inv(a) @ (e - 1.0)) @ e)[0, 0]
        assert l1.adaptation_gain(lam, ts) == pytest.approx(want, rel=1e-10)


@pytest.mark.parametrize("preset", ["quad-rotor-fault", "crazyflie-fault"])
def test_under_a_30_percent_rotor_loss_l1_beats_se3_clearly(preset):
    """It is SE(3) plus adaptation: with rotor 1 at 70 % the after-fault RMS error falls at least
    fourfold (measured: 0.29 -> 0.070 m on quad-rotor-fault, 0.54 -> 0.0023 m on crazyflie-fault)."""
    onset = load_scenario(preset).faults.onset
    scn = load_scenario(preset, ["faults.rotor_eps=[0.3,0,0,0]", f"sim.t_final={onset + 20:g}"])
    se3, l1r = simulate(scn, "se3"), simulate(scn, "l1")
    assert se3.status is ExitStatus.COMPLETED and l1r.status is ExitStatus.COMPLETED
    m_se3, m_l1 = se3.metrics(), l1r.metrics()
    assert m_l1["pos_err_rms_settled"] < 0.25 * m_se3["pos_err_rms_settled"]
    assert m_l1["pos_err_peak_after_fault"] < 0.5 * m_se3["pos_err_peak_after_fault"]
    k = len(l1r.time) // 2  # its attitude error is read under its own name
    rot, rd = rotation_of(l1r["gamma"][k]), rotation_of(l1r["gamma_c"][k])
    s = 0.5 * (rd.T @ rot - rot.T @ rd)
    assert np.allclose(l1r["e_R"][k], [-s[1, 2], s[0, 2], -s[0, 1]], atol=1e-12)
