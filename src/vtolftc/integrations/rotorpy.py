"""vtolftc's controllers inside RotorPy (``pip install -e '.[rotorpy]'``).

``RotorPyController(quad_params, controller="rftc")`` is a RotorPy controller: its
``update(t, state, flat_output)`` returns every command key RotorPy's ``Multirotor`` reads
(``cmd_motor_speeds``, ``cmd_motor_thrusts``, ``cmd_thrust``, ``cmd_moment``, ``cmd_q``, ``cmd_w``,
``cmd_v``, ``cmd_acc``), and it keeps the law's memory between calls. It steps
``vtolftc.Controller``, the simulator's own compiled law, on a scenario built from RotorPy's
``quad_params``: mass, inertia, rotor layout (RotorPy's "x", or a "plus" frame) and arm from
``rotor_pos``, C = k_m / k_eta, rotor limits k_eta w_min^2, k_eta w_max^2 and the motor time
constant ``tau_m``. The law's parameters come from the ``base`` scenario, by default
``airframe-fault``, which sizes them from that vehicle and from ``control_dt``
(``controller.sizing = "airframe"``, ``vtolftc.control.sizing``); ``overrides`` (``--set`` lines) win.

``from_rotorpy(controller, quad_params)`` goes the other way: any RotorPy controller (an object with
``update(t, state, flat_output)``, as RotorPy's ``SE3Control``) as a vtolftc Python controller, flown
by vtolftc's simulator, ``compare`` and faults (``vtolftc.sim.callback``); RotorPy's state dict
(quaternion x, y, z, w) and flat outputs are built from vtolftc's at the border.

``FaultyMultirotor(quad_params, faults)`` is RotorPy's own vehicle model with vtolftc's faults
(a ``vtolftc.scenario.config.Faults`` record: per rotor (13)-(14) and on the wrench (8)-(9)).

RotorPy's vehicles integrate each step with SciPy's ``solve_ivp``, which guesses its first step at every
call; after a fault the guess is short (2-5 RK45 steps per 2 ms step, measured). RotorPy's own keyword
``integrator_kwargs={"method": "RK45", "first_step": 1 / sim_rate}`` (of ``Multirotor``, and so of
``FaultyMultirotor``) starts from the period under the same error control: ftc's lost rotor on the hummingbird
flew in 11.5 s instead of 21.0 s, its path within 2e-8 m of the default's over 12 s (tests/test_rotorpy.py,
``ONE_STEP``).

RotorPy is imported only where it is used (``FaultyMultirotor``): ``RotorPyController`` reads the
dicts RotorPy passes and needs nothing of it.

    from rotorpy.vehicles.hummingbird_params import quad_params
    ctrl = RotorPyController(quad_params, controller="se3", control_dt=1 / 500)
    Environment(vehicle=Multirotor(quad_params), controller=ctrl, trajectory=..., sim_rate=500).run(...)
"""

from __future__ import annotations

import math

import numpy as np

from ..base.records import MAX_ROTORS
from ..errors import ConfigError, ConfigTypeError
from ..model import airframe
from ..model.rotation import quat_of, theta_of
from ..scenario.config import load_scenario
from ..sim.stepping import Controller, Setpoint, State

REQUIRED = (
    "mass", "Ixx", "Iyy", "Izz", "Ixy", "Ixz", "Iyz", "num_rotors", "rotor_pos", "rotor_directions",
    "k_eta", "k_m", "rotor_speed_min", "rotor_speed_max", "tau_m",
)  # fmt: skip
ROTOR_KEYS = ("r1", "r2", "r3", "r4")  # RotorPy's quadrotors' rotor names (its "x" layout, vtolftc's numbering)


def no_faults(n: int) -> tuple[str, ...]:
    """``--set`` lines of a controller's scenario with no fault and no disturbance, for ``n`` rotors: inside
    RotorPy, RotorPy's vehicle has them."""
    zeros, oks = "[" + ",".join(["0"] * n) + "]", "[" + ",".join(["'ok'"] * n) + "]"
    return ("faults.eps=0", "faults.eps_tau=[0,0,0]", "faults.T_d=0", "faults.tau_d=[0,0,0]",
            f"faults.rotor_eps={zeros}", f"faults.rotor_bias={zeros}", f"faults.rotor_mode={oks}",
            "disturbance.kind='none'")  # fmt: skip




def _quad_layout(pos: np.ndarray, dirs: np.ndarray) -> tuple[str, float] | None:
    """("x" or "plus", D) where rotor positions (4, 3) and directions are one of vtolftc's closed-form
    quadrotors in its numbering (spin +, -, +, -), else None (the rotors are then a "custom" table)."""
    arm = float(np.mean(np.linalg.norm(pos[:, :2], axis=1)))
    for name in airframe.QUAD_LAYOUTS:
        if np.allclose(pos, airframe.quad_positions(name, arm), atol=1e-3 * arm):
            if np.array_equal(np.sign(dirs), [1, -1, 1, -1]):
                return name, arm
    return None


def _rotors(qp: dict) -> tuple[np.ndarray, np.ndarray]:
    """RotorPy's rotor positions (n, 3), in the order of its ``rotor_pos`` dict (RotorPy's own), and
    directions (n,), checked against ``num_rotors``."""
    n = qp["num_rotors"]
    if not isinstance(n, (int, np.integer)) or not 4 <= n <= MAX_ROTORS:
        raise ConfigError("quad_params['num_rotors']", n, f"a number of rotors from 4 to {MAX_ROTORS}")
    rp = qp["rotor_pos"]
    if not isinstance(rp, dict) or len(rp) != n:
        raise ConfigError("quad_params['rotor_pos']", f"<{len(rp) if isinstance(rp, dict) else type(rp).__name__}"
                          " entries>", f"a dict of num_rotors = {n} positions [x, y, z] [m]")  # fmt: skip
    pos = np.array([np.asarray(v, dtype=float).reshape(3) for v in rp.values()])
    dirs = np.asarray(qp["rotor_directions"], dtype=float).ravel()
    if dirs.size != n or not np.all(np.abs(dirs) == 1.0):
        raise ConfigError("quad_params['rotor_directions']", dirs.tolist(), f"{n} entries, each 1 or -1")
    return pos, dirs


def scenario_overrides(quad_params: dict) -> list[str]:
    """``--set`` lines that put RotorPy's vehicle into a vtolftc scenario: RotorPy's quadrotors as
    vtolftc's "x" or "plus" (the closed-form mixer (12)), any other ``num_rotors`` (4 to 8) as a
    "custom" rotor table of ``rotor_pos`` and ``rotor_directions`` (+1: drag torque +C f about
    body z, vtolftc's "P")."""
    if not isinstance(quad_params, dict):
        raise ConfigTypeError("quad_params", quad_params, "RotorPy's quad_params dict")
    missing = [k for k in REQUIRED if k not in quad_params]
    if missing:
        raise ConfigError(
            "quad_params", f"<dict without {missing[0]!r}>", f"a dict with the keys {', '.join(REQUIRED)}"
        )
    qp = quad_params
    pos, dirs = _rotors(qp)
    n = len(pos)
    quad = _quad_layout(pos, dirs) if n == 4 else None
    if quad is not None:
        layout = [f"vehicle.layout='{quad[0]}'", f"vehicle.arm={quad[1]!r}"]
    else:
        spin = "".join("P" if d > 0 else "N" for d in dirs)
        arm = float(np.mean(np.linalg.norm(pos[:, :2], axis=1)))
        layout = ["vehicle.layout='custom'", f"vehicle.rotor_positions={pos.tolist()}", f"vehicle.spin='{spin}'",
                  f"vehicle.arm={arm!r}"]  # fmt: skip
    inertia = [[qp["Ixx"], qp["Ixy"], qp["Ixz"]], [qp["Ixy"], qp["Iyy"], qp["Iyz"]], [qp["Ixz"], qp["Iyz"], qp["Izz"]]]
    f_max = qp["k_eta"] * qp["rotor_speed_max"] ** 2
    f_min = qp["k_eta"] * qp["rotor_speed_min"] ** 2
    m = float(qp["mass"])
    return [
        f"vehicle.mass={m!r}",
        f"vehicle.inertia={[[float(v) for v in row] for row in inertia]}",
        "vehicle.gravity=9.81",  # RotorPy's
        *layout,
        f"vehicle.anti_torque={float(qp['k_m'] / qp['k_eta'])!r}",
        "actuators.model='rotors'",
        f"actuators.thrust_to_weight={n * f_max / (m * 9.81)!r}",
        f"actuators.f_min={float(f_min)!r}",
        f"actuators.time_constant={float(qp['tau_m'])!r}",
        "controller.se3_kp_att=" + repr(float(qp.get("kp_att", 310.0))),
        "controller.se3_kd_att=" + repr(float(qp.get("kd_att", 57.0))),
    ]


class RotorPyController:
    """A RotorPy controller that flies a vtolftc controller ("rftc", "baseline", "se3", ..., "ftc").

    With "ftc" the rotor-loss detector of ``[fdi]`` runs inside ``update`` on the states RotorPy hands it and
    the commands it sent (``self.controller.detected`` lists what it named), and a rotor it names leaves the
    allocation then: the law needs no fault from the caller (tests/test_rotorpy.py flies RotorPy's
    hummingbird through the loss of rotor 1).

    Args:
        quad_params: RotorPy's vehicle dict (``rotorpy.vehicles.*_params.quad_params``).
        controller: the name of a vtolftc controller.
        control_dt: the period RotorPy calls ``update`` at (1 / sim_rate) [s]; the law's estimators
            assume it. None: the base scenario's ``sim.control_dt``.
        base: the scenario the law's parameters come from (default: sized from ``quad_params``);
            overrides: ``--set`` lines on top.
        faults: the faults of the vehicle RotorPy flies (``FaultyMultirotor``'s), or None: only their rotor
            modes and onsets are read, so that a rotor lost, stuck or held leaves the allocation at its
            onset (``actuators.isolate``, an oracle: the scenario's own fault time) where the detector does
            not run; the law sees no fault.
    """

    def __init__(self, quad_params: dict, controller: str = "rftc", control_dt: float | None = None,
                 base: str = "airframe-fault", overrides: tuple[str, ...] = (), faults=None):  # fmt: skip
        sets = scenario_overrides(quad_params)
        n = int(quad_params["num_rotors"])
        if control_dt is not None:
            sets += [f"sim.dt={control_dt!r}", f"sim.control_dt={control_dt!r}", f"sim.log_dt={control_dt!r}"]
        sets += no_faults(n)
        if faults is not None:
            f = _as_faults(faults).for_rotors(n)
            sets += [f"faults.rotor_mode={list(f.rotor_mode)}", f"faults.rotor_onset={list(f.rotor_onsets())}",
                     f"faults.rotor_stuck_value={list(f.rotor_stuck_value)}"]  # fmt: skip
        self.scenario = load_scenario(base, [*sets, *overrides])
        self.controller = Controller.from_scenario(self.scenario, controller)
        self.k_eta = float(quad_params["k_eta"])

    def reset(self) -> None:
        self.controller.reset()

    def update(self, t, state, flat_output) -> dict:
        """RotorPy's controller call: ``state`` (x, v, q [i, j, k, w], w), ``flat_output`` (x, x_dot,
        x_ddot, x_dddot, x_ddddot, yaw, yaw_dot[, yaw_ddot]) -> RotorPy's command dict."""
        s = State(state["x"], state["v"], state["q"], state["w"])
        fo = flat_output
        sp = Setpoint(
            fo["x"], fo.get("x_dot", np.zeros(3)), fo.get("x_ddot", np.zeros(3)),
            yaw=float(fo.get("yaw", 0.0)), yaw_rate=float(fo.get("yaw_dot", 0.0)),
            yaw_acceleration=float(fo.get("yaw_ddot", 0.0)),
            jerk=fo.get("x_dddot", np.zeros(3)), snap=fo.get("x_ddddot", np.zeros(3)),
        )  # fmt: skip
        cmd = self.controller.step(float(t), s, sp, quat_order="xyzw")
        from ..base import records as L

        out = cmd.diagnostics
        w_, x_, y_, z_ = quat_of(out[L.CO_GC : L.CO_GC + 3])
        f = cmd.rotor_thrusts
        return {
            "cmd_motor_speeds": np.sqrt(np.maximum(f, 0.0) / self.k_eta),
            "cmd_motor_thrusts": f.copy(),
            "cmd_thrust": cmd.thrust,
            "cmd_moment": cmd.torque.copy(),
            "cmd_q": np.array([x_, y_, z_, w_]),
            "cmd_w": theta_of(out[L.CO_GAMMA : L.CO_GAMMA + 3]) @ out[L.CO_GCD : L.CO_GCD + 3],
            "cmd_v": np.asarray(sp.velocity, dtype=float),
            "cmd_acc": out[L.CO_UC : L.CO_UC + 3].copy(),
        }


class FromRotorPy:
    """A RotorPy controller as a vtolftc Python controller (``step(t, state, setpoint) -> Command``).

    Each step builds RotorPy's state dict (``x``, ``v``, ``q`` scalar last, ``w``; ``wind`` and
    ``rotor_speeds`` zero: vtolftc's plant does not tell them) and flat outputs from vtolftc's
    state and setpoint (both z up, earth frame; body rates in the body frame), calls ``update`` and
    returns, by ``level``: "wrench" (default) ``cmd_thrust`` and ``cmd_moment``; "rotors"
    ``cmd_motor_thrusts`` (RotorPy's numbering is vtolftc's "x" layout), or ``k_eta`` times the
    squares of ``cmd_motor_speeds`` when only those are given.
    """

    LEVELS = ("wrench", "rotors")

    def __init__(self, controller, quad_params: dict | None = None, level: str = "wrench", name: str | None = None):
        if not callable(getattr(controller, "update", None)):
            raise ConfigTypeError("controller", controller, "a RotorPy controller: an object with update(t, state, flat_output)")
        if level not in self.LEVELS:
            raise ConfigError("level", level, "one of 'wrench', 'rotors'")
        self.controller = controller
        self.level = level
        self.k_eta = float(quad_params["k_eta"]) if quad_params is not None and "k_eta" in quad_params else None
        self.n_rotors = int(quad_params.get("num_rotors", 4)) if quad_params is not None else 4
        self.name = name or type(controller).__name__

    def step(self, t, state, sp):
        from ..sim.stepping import Command

        w, x, y, z = state.quaternion
        st = {"x": np.asarray(state.position), "v": np.asarray(state.velocity), "q": np.array([x, y, z, w]),
              "w": np.asarray(state.omega), "wind": np.zeros(3), "rotor_speeds": np.zeros(self.n_rotors)}  # fmt: skip
        flat = {"x": np.asarray(sp.position), "x_dot": np.asarray(sp.velocity), "x_ddot": np.asarray(sp.acceleration),
                "x_dddot": np.asarray(sp.jerk), "x_ddddot": np.asarray(sp.snap), "yaw": sp.yaw,
                "yaw_dot": sp.yaw_rate, "yaw_ddot": sp.yaw_acceleration}  # fmt: skip
        out = self.controller.update(t, st, flat)
        if self.level == "wrench" and "cmd_thrust" in out and "cmd_moment" in out:
            return Command.wrench(out["cmd_thrust"], out["cmd_moment"])
        if "cmd_motor_thrusts" in out:
            return Command.rotors(out["cmd_motor_thrusts"])
        if "cmd_motor_speeds" in out and self.k_eta is not None:
            return Command.rotors(self.k_eta * np.square(np.asarray(out["cmd_motor_speeds"], dtype=float)))
        raise ValueError(f"update returned {sorted(out)}: none of cmd_thrust and cmd_moment, cmd_motor_thrusts, "
                         "or cmd_motor_speeds with quad_params' k_eta")  # fmt: skip


def from_rotorpy(controller, quad_params: dict | None = None, level: str = "wrench", name: str | None = None):
    """Any RotorPy controller as a vtolftc Python controller (``FromRotorPy``):
    ``simulate(scenario, from_rotorpy(SE3Control(quad_params), quad_params))``."""
    return FromRotorPy(controller, quad_params, level, name)


def faulty_multirotor_class():
    """``FaultyMultirotor``, made on first use so that this module imports without RotorPy."""
    global _FAULTY
    if _FAULTY is None:
        from rotorpy.vehicles.multirotor import Multirotor

        class FaultyMultirotor(Multirotor):
            """RotorPy's ``Multirotor`` with vtolftc's faults (a ``vtolftc.scenario.config.Faults`` record).

            Per rotor, from its onset (``faults.rotor_onset`` or ``faults.onset``): loss of
            efficiency eps_j(t) of (13)-(14), as the rotor's thrust and drag torque coefficients
            scaled by (1 - eps_j) (its speed by sqrt(1 - eps_j) in RotorPy's wrench), a thrust
            bias f_j,d(t) along body z at the rotor (with its lever arm and its drag torque C f_j,d),
            and the modes of ``faults.rotor_mode``: ``lost`` (no thrust), ``stuck`` (the rotor turns at
            the speed that gives ``rotor_stuck_value`` of thrust, k_eta w^2 = f, within its speed limits), ``hold`` (it keeps the
            speed it had at the start of the first step at or after its onset). A rotor in one of these
            modes has no loss of efficiency or bias. On the body wrench (8)-(9): thrust T (1 - eps) + T_d
            along body z, torque (I - Upsilon) tau + tau_d. Signals are evaluated once per RotorPy
            step, at its start; time is counted from the vehicle's first step.
            """

            def __init__(self, quad_params, faults, **kwargs):
                qp = quad_params
                if qp.get("num_rotors") != 4:
                    # RotorPy 3.0's Multirotor inverts its 4 x n allocation matrix when it is built, which
                    # only a quadrotor's is: built as a stand-in quadrotor, then given the n rotors
                    # (geometry, directions) and the least-norm inverse of that matrix (read only by its
                    # cmd_ctbm / cmd_ctbr abstractions)
                    pos, dirs = _rotors(qp)
                    square = {k: np.array([x, y, 0.0]) for k, (x, y) in zip(ROTOR_KEYS, ((1, 1), (1, -1), (-1, -1), (-1, 1)), strict=True)}
                    stand_in = dict(qp, num_rotors=4, rotor_directions=np.array([1, -1, 1, -1]), rotor_pos=square)
                    super().__init__(stand_in, **kwargs)
                    self.num_rotors, self.rotor_pos, self.rotor_dir = len(pos), qp["rotor_pos"], dirs
                    self.extract_geometry()
                    lever = np.cross(pos, [0.0, 0.0, 1.0])[:, :2].T
                    self.f_to_TM = np.vstack([np.ones(len(pos)), lever, (self.k_m / self.k_eta) * dirs])
                    self.TM_to_f = np.linalg.pinv(self.f_to_TM)
                else:
                    super().__init__(qp, **kwargs)
                faults = _as_faults(faults).for_rotors(self.num_rotors)  # a list of another length: one line naming n
                self.faults = faults
                self.t = 0.0
                self._bank = _fault_bank(faults)
                self._locked = np.full(self.num_rotors, np.nan)  # the speed of a stuck or held rotor, once it acts
                self.signals_now()

            def statedot(self, state, control, t_step):
                if self.num_rotors == 4:
                    return super().statedot(state, control, t_step)
                s_dot = self._s_dot_fn(0.0, _pack_state(state), _commanded_speeds(self, state, control))
                return {"vdot": s_dot[3:6], "wdot": s_dot[10:13]}

            def step(self, state, control, t_step):
                self.signals_now()
                onsets = self.faults.rotor_onsets()
                for j, mode in enumerate(self.faults.rotor_mode):
                    if self.t >= onsets[j] and np.isnan(self._locked[j]):
                        if mode == "stuck":
                            w = math.sqrt(self.faults.rotor_stuck_value[j] / self.k_eta)
                            self._locked[j] = min(max(w, self.rotor_speed_min), self.rotor_speed_max)
                        elif mode == "hold":
                            self._locked[j] = float(state["rotor_speeds"][j])
                out = super().step(state, control, t_step) if self.num_rotors == 4 else _advance(self, state, control, t_step)
                self.t += t_step
                return out

            def signals_now(self):
                """The faults at ``self.t`` (a step's start), worked out once a step (``_step_faults``)."""
                self._speed_factor, self._locked_now, self._bias, self._body = _step_faults(
                    self.faults, self._bank, self.t, self.num_rotors)

            def compute_body_wrench(self, body_rates, rotor_speeds, body_airspeed_vector):
                speeds = np.array(rotor_speeds, dtype=float)
                if self._locked_now.size:
                    speeds[self._locked_now] = self._locked[self._locked_now]
                f, m = super().compute_body_wrench(body_rates, speeds * self._speed_factor, body_airspeed_vector)
                bias = self._bias
                if bias is not None:
                    forces = np.zeros((3, self.num_rotors))
                    forces[2] = bias
                    m = m - np.einsum("ijk, ik->j", Multirotor.hat_map(self.rotor_geometry), forces)
                    m[2] += float(np.sum(self.rotor_dir * (self.k_m / self.k_eta) * bias))
                    f = f + np.array([0.0, 0.0, bias.sum()])
                thrust_kept, thrust_bias, torque_kept, torque_bias = self._body
                f = f.copy()
                f[2] = thrust_kept * f[2] + thrust_bias
                return f, torque_kept * m + torque_bias

        _FAULTY = FaultyMultirotor
    return _FAULTY


_FAULTY = None


def _step_faults(faults, bank, t: float, n: int):
    """What ``FaultyMultirotor.compute_body_wrench`` applies over a step that starts at ``t``: each of the n rotors'
    speed factor sqrt(1 - eps_j), the rotors locked (stuck or held: their indices), the rotor biases (None where
    all are zero), and the body's (1 - eps_T, T_d, 1 - Upsilon, tau_d) of (8)-(9)."""
    s = bank.evaluate([t])[0]
    eps_r = np.array(s[8 : 8 + n])
    bias = np.array(s[8 + n : 8 + 2 * n])
    onsets = faults.rotor_onsets()
    locked = []
    for j, mode in enumerate(faults.rotor_mode):
        if mode == "ok" or t < onsets[j]:
            continue
        eps_r[j] = bias[j] = 0.0
        if mode == "lost":
            eps_r[j] = 1.0
        else:
            locked.append(j)
    body = (1.0 - s[0], s[4], 1.0 - np.array(s[1:4]), np.array(s[5:8]))
    return (np.sqrt(np.clip(1.0 - eps_r, 0.0, 1.0)), np.array(locked, dtype=int),
            bias if np.any(bias != 0.0) else None, body)  # fmt: skip


def _pack_state(state) -> np.ndarray:
    """RotorPy's state vector for n rotors (RotorPy 3.0's own packing is written for 4)."""
    return np.concatenate([state["x"], state["v"], state["q"], state["w"], state["wind"],
                           np.asarray(state["rotor_speeds"], dtype=float)])  # fmt: skip


def _commanded_speeds(vehicle, state, control) -> np.ndarray:
    return np.clip(vehicle.get_cmd_motor_speeds(state, control), vehicle.rotor_speed_min, vehicle.rotor_speed_max)


def _advance(vehicle, state, control, t_step) -> dict:
    """RotorPy's ``Multirotor.step`` for n rotors: its dynamics ``_s_dot_fn``, its integrator, its rotor speed
    limits and motor noise, with the state packed for n rotors."""
    import scipy.integrate
    from rotorpy.vehicles.multirotor import Multirotor

    cmd = _commanded_speeds(vehicle, state, control)
    sol = scipy.integrate.solve_ivp(lambda t, s: vehicle._s_dot_fn(t, s, cmd), (0.0, t_step), _pack_state(state),
                                    **vehicle.integrator_kwargs)  # fmt: skip
    out = Multirotor._unpack_state(sol["y"][:, -1].copy())
    out["q"] = out["q"] / np.linalg.norm(out["q"])
    if vehicle._enable_ground and vehicle._on_ground(out):
        out = vehicle._handle_vehicle_on_ground(out)
    noise = np.random.normal(scale=np.abs(vehicle.motor_noise), size=(vehicle.num_rotors,))
    out["rotor_speeds"] = np.clip(out["rotor_speeds"] + noise, vehicle.rotor_speed_min, vehicle.rotor_speed_max)
    return out


def _as_faults(faults):
    from ..scenario.config import Faults

    if not isinstance(faults, Faults):
        raise ConfigTypeError("faults", faults, "a vtolftc.scenario.config.Faults record")
    return faults


def _fault_bank(faults):
    """The fault channels of a Faults record: eps, eps_tau (3), T_d, tau_d (3), rotor eps (n), rotor bias (n)."""
    from ..model.signals import SignalBank, parse_terms

    exprs = [("faults.eps", faults.eps)] + [(f"faults.eps_tau[{i}]", e) for i, e in enumerate(faults.eps_tau)]
    exprs += [("faults.T_d", faults.T_d)] + [(f"faults.tau_d[{i}]", e) for i, e in enumerate(faults.tau_d)]
    exprs += [(f"faults.rotor_eps[{i}]", e) for i, e in enumerate(faults.rotor_eps)]
    exprs += [(f"faults.rotor_bias[{i}]", e) for i, e in enumerate(faults.rotor_bias)]
    onsets = [faults.onset] * 8 + list(faults.rotor_onsets()) * 2
    since = 1.0 if faults.clock == "since_onset" else 0.0
    return SignalBank.build([parse_terms(e, k) for k, e in exprs], onsets, [since] * len(exprs))


def __getattr__(name):  # ``from vtolftc.integrations.rotorpy import FaultyMultirotor``
    if name == "FaultyMultirotor":
        return faulty_multirotor_class()
    raise AttributeError(name)
