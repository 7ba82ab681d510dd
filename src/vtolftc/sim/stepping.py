"""The control law as an object a user steps from any loop, and one plant step.

``Controller`` calls the very compiled step the simulator calls (``control.registry.control_step``, and the
rotor allocator when ``actuators.model = "rotors"``), with the law's memory (derivative
estimators, command filter) kept between calls: a run stepped through it reproduces the
simulator's commands to the last bit (tested). ``plant_step`` advances the plant (4)-(7) by one
classical RK4 step with the same kernels as the simulator.

Conventions (as everywhere in vtolftc): z up, earth-frame position and velocity, the
body-to-earth attitude quaternion, body rates; SI units. Quaternions are scalar first
``[w, x, y, z]`` unless ``quat_order="xyzw"`` (RotorPy's and SciPy's order) is given.

    ctrl = Controller.from_scenario(load_scenario("practical-b"))
    cmd = ctrl.step(t, State(p, v, q, w), Setpoint(p_r, v_r, a_r, yaw=psi_r))
    cmd.thrust, cmd.torque, cmd.rotor_thrusts, cmd.barrier_left
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from .._jit import allocating, kernel
from ..base import records as L
from ..control.registry import N_CSTATE, allocated, control_step, pack_controller
from ..control.registry import spec as controller_spec
from ..errors import ConfigError, ConfigTypeError
from ..model.actuators import ALLOC_WORK, ROTOR_HOLD, ROTOR_LOST, allocate_wrench, mark_out
from ..model.fdi import FDI_WORK, fdi_step, pack_fdi
from ..model.references import eval_reference
from ..scenario.config import Scenario, Vehicle, as_scenario
from . import addresses
from .addresses import block, matrix, vector
from .loop import init_stats
from .packing import initial_state, pack_model, pack_reference, pack_rotor_faults, pack_vehicle

QUAT_ORDERS = ("wxyz", "xyzw")
_NONE = np.zeros(0)  # the diagnostics of a command a Python controller builds: none


def _vector(name: str, v, n: int) -> np.ndarray:
    if type(v) is np.ndarray and v.dtype == np.float64:  # the common case, without asarray's checks
        a = v.reshape(-1)
    else:
        try:
            a = np.asarray(v, dtype=np.float64).reshape(-1)
        except (TypeError, ValueError):
            raise ConfigTypeError(name, v, f"{n} numbers") from None
    if a.size != n:
        raise ConfigError(name, v, f"{n} numbers (got {a.size})")
    if not np.isfinite(a).all():
        raise ConfigError(name, v, f"{n} finite numbers")
    return a


@dataclass(frozen=True)
class State:
    """A plant state: position [m] and velocity [m/s] (earth frame, z up), attitude quaternion
    (body to earth), body rates [rad/s]."""

    position: Sequence[float]
    velocity: Sequence[float]
    quaternion: Sequence[float]
    omega: Sequence[float]

    def as_array(self, quat_order: str = "wxyz") -> np.ndarray:
        """The state as vtolftc's (13,) array ``[p, v, q (w first), omega]``."""
        x = np.empty(L.N_X)
        x[L.X_P : L.X_P + 3] = _vector("state.position", self.position, 3)
        x[L.X_V : L.X_V + 3] = _vector("state.velocity", self.velocity, 3)
        q = _vector("state.quaternion", self.quaternion, 4)
        norm = float(np.linalg.norm(q))
        if not norm > 1e-9:
            raise ConfigError("state.quaternion", self.quaternion, "a quaternion of nonzero norm")
        if abs(norm - 1.0) > 1e-9:  # a unit quaternion is taken as it is (the simulator's own, bit for bit)
            q = q / norm
        x[L.X_Q : L.X_Q + 4] = q if quat_order == "wxyz" else (q[3], q[0], q[1], q[2])
        x[L.X_W : L.X_W + 3] = _vector("state.omega", self.omega, 3)
        return x


@dataclass(frozen=True)
class Setpoint:
    """What the vehicle is to track at one instant: position and its derivatives (earth frame),
    yaw and its derivatives. Jerk and snap are optional (zero); the law of the paper uses
    position, velocity, acceleration, yaw and the yaw's first two derivatives."""

    position: Sequence[float]
    velocity: Sequence[float] = (0.0, 0.0, 0.0)
    acceleration: Sequence[float] = (0.0, 0.0, 0.0)
    yaw: float = 0.0
    yaw_rate: float = 0.0
    yaw_acceleration: float = 0.0
    jerk: Sequence[float] = (0.0, 0.0, 0.0)
    snap: Sequence[float] = (0.0, 0.0, 0.0)

    def as_array(self) -> np.ndarray:
        r = np.zeros(L.N_REFOUT)
        r[L.RO_P : L.RO_P + 3] = _vector("setpoint.position", self.position, 3)
        r[L.RO_V : L.RO_V + 3] = _vector("setpoint.velocity", self.velocity, 3)
        r[L.RO_A : L.RO_A + 3] = _vector("setpoint.acceleration", self.acceleration, 3)
        r[L.RO_J : L.RO_J + 3] = _vector("setpoint.jerk", self.jerk, 3)
        r[L.RO_S : L.RO_S + 3] = _vector("setpoint.snap", self.snap, 3)
        yaw = _vector("setpoint.yaw", [self.yaw, self.yaw_rate, self.yaw_acceleration], 3)
        r[L.RO_PSI], r[L.RO_PSI_D], r[L.RO_PSI_DD] = yaw
        return r


@dataclass(frozen=True)
class Command:
    """One control step's output.

    A controller written in Python returns ``Command.wrench(thrust, torque)`` or
    ``Command.rotors(thrusts)`` (``vtolftc.sim.callback``).

    Attributes:
        thrust: desired collective thrust T_n of (20) [N] (None in ``Command.rotors``).
        torque: desired body torque tau_n of (28) [N m] (3,) (None in ``Command.rotors``).
        rotor_thrusts: rotor thrust commands after allocation [N] (n,), one per rotor of the vehicle,
            with ``actuators.model = "rotors"``; None with ideal actuators.
        unallocated: desired minus allocated [T, tau_x, tau_y, tau_z] (4,), or None.
        u_cz_nonpositive: u_c,z <= 0: the extraction (21) is meaningless this step.
        barrier_left: |theta_e| >= k_theta: the state is outside the barrier of (26); the torque is
            what ``controller.on_barrier_left`` makes of it ("saturate": Gamma_1 held; "stop":
            evaluated at the pole, not to be applied).
        force_limited: a practical limit of the force command acted.
        diagnostics: the law's whole output (N_COUT,), layout ``vtolftc.base.records.CO_*``.
    """

    thrust: float | None
    torque: np.ndarray | None
    rotor_thrusts: np.ndarray | None
    unallocated: np.ndarray | None
    u_cz_nonpositive: bool
    barrier_left: bool
    force_limited: bool
    diagnostics: np.ndarray = field(repr=False)

    @classmethod
    def wrench(cls, thrust: float, torque) -> Command:
        """A command at the wrench level, as a controller written in Python returns it: thrust along
        body z [N] and body torque (3,) [N m]."""
        return cls(thrust, np.asarray(torque, dtype=np.float64), None, None, False, False, False, _NONE)

    @classmethod
    def rotors(cls, thrusts) -> Command:
        """A command at the rotor level: the vehicle's n rotor thrusts [N] (vtolftc's numbering,
        ``vtolftc.model.airframe``)."""
        return cls(None, None, np.asarray(thrusts, dtype=np.float64), None, False, False, False, _NONE)

    @property
    def in_domain(self) -> bool:
        """False where the law left its domain (u_c,z <= 0 or the barrier of (26))."""
        return not (self.u_cz_nonpositive or self.barrier_left)


class Detector:
    """The rotor-loss detector of ``[fdi]`` (``vtolftc.model.fdi.fdi_step``, the simulator's) stepped from
    outside, one control step a call: ``Controller.step`` runs it on the states it is given, ``vtolftc fdi``
    over a saved run's log.

    Args:
        scenario: the scenario whose ``[fdi]``, airframe and control period it takes (its detector is
            packed whether ``fdi.model`` is on or not).
        cveh: the vehicle as the law knows it (``pack_model``).
    """

    def __init__(self, scenario: Scenario, cveh: np.ndarray):
        self.sim = np.zeros(L.N_SIM)
        self.sim[L.SIM_DT] = scenario.sim.control_dt
        self.sim[L.SIM_CTRL_EVERY] = 1.0
        pack_fdi(scenario, self.sim)
        self.cveh = cveh
        self.n_rotors = scenario.vehicle.n_rotors
        self.isolates = self.sim[L.SIM_FDI_ISOLATE] != 0.0  # its verdicts take rotors out of the allocation
        self._lp = np.zeros(L.N_LOOP)
        self._stats = np.zeros(L.N_STAT)
        self._work = np.empty(FDI_WORK)
        self.reset()

    def reset(self) -> None:
        """Forget every verdict and filter: the next step is a first step."""
        self._lp[:] = 0.0
        self._lp[L.LOOP_FDI_CAND] = -1.0
        init_stats(self._stats)
        self.steps = 0

    @property
    def stats0(self) -> np.ndarray:
        """Its statistics before a first step (N_STAT,)."""
        s = np.zeros(L.N_STAT)
        init_stats(s)
        return s

    def step(self, x: np.ndarray, t: float, f_cmd: np.ndarray) -> None:
        """One control step: ``x`` (N_X,) the state as measured at ``t`` [s], ``f_cmd`` (MAX_ROTORS,) the rotor
        commands just allocated (held over the coming period)."""
        fdi_step(x, t, self.steps, f_cmd, self.sim, self.cveh, self._lp, self._stats, self._work)
        self.steps += 1

    @property
    def rf(self) -> np.ndarray:
        """Its verdicts as a rotor fault record (N_RF,): LOST from each detection (a view)."""
        return self._lp[L.LOOP_FDI_RF : L.LOOP_FDI_RF + L.N_RF]

    @property
    def detected(self) -> list[tuple[int, float]]:
        """The rotors named so far: (rotor, 1-based; time [s]), in order of time."""
        rf = self.rf
        found = [(j + 1, float(rf[L.RF_ONSET + j])) for j in range(self.n_rotors) if rf[L.RF_MODE + j] == ROTOR_LOST]
        return sorted(found, key=lambda d: (d[1], d[0]))

    @property
    def peak_share(self) -> float:
        """The largest missing share a well-fitting single rotor showed before the first detection."""
        return float(self._stats[L.STAT_FDI_PEAK])


_new = object.__new__
_F64 = np.dtype(np.float64)
_REAL = frozenset((float, np.float64))
_FAST = 0  # what the compiled gathers return when the arguments need nothing more


def _vec(a, n: int) -> bool:
    """Whether ``a`` is a float64 ndarray of shape (n,): what the compiled gathers take as it is."""
    return type(a) is np.ndarray and a.dtype is _F64 and a.shape == (n,)


@kernel
def _gather_state(p, v, q, w, xyzw, x):
    """``State.as_array`` for a state whose fields are all finite and whose quaternion's norm is within 1e-9
    of 1 (taken as it is): the (N_X,) array into ``x``, and _FAST; else 1 (``as_array`` then says what is
    wrong, or normalises)."""
    for i in range(3):
        x[L.X_P + i] = p[i]
        x[L.X_V + i] = v[i]
        x[L.X_W + i] = w[i]
    for i in range(4):
        x[L.X_Q + i] = q[(i + 3) % 4] if xyzw else q[i]
    n2 = 0.0
    for i in range(4):
        n2 += x[L.X_Q + i] * x[L.X_Q + i]
    ok = abs(math.sqrt(n2) - 1.0) <= 1e-9
    for i in range(L.N_X):
        ok = ok and math.isfinite(x[i])
    return _FAST if ok else 1


@kernel
def _gather_setpoint(pos, vel, acc, jerk, snap, yaw, yaw_rate, yaw_acc, r):
    """``Setpoint.as_array`` for a setpoint of finite float64 fields: into ``r`` (N_REFOUT,), and _FAST; else 1."""
    for i in range(L.N_REFOUT):
        r[i] = 0.0
    for i in range(3):
        r[L.RO_P + i] = pos[i]
        r[L.RO_V + i] = vel[i]
        r[L.RO_A + i] = acc[i]
        r[L.RO_J + i] = jerk[i]
        r[L.RO_S + i] = snap[i]
    r[L.RO_PSI] = yaw
    r[L.RO_PSI_D] = yaw_rate
    r[L.RO_PSI_DD] = yaw_acc
    ok = True
    for i in range(L.N_REFOUT):
        ok = ok and math.isfinite(r[i])
    return _FAST if ok else 1


# Controller.step's arrays handed over once (sim.addresses): the airframe, the law's vehicle, parameters and
# memory, its matrices and vectors, the allocator's work, the rotors the allocation takes out (the detector's
# verdicts or the scenario's faults), the scenario's faults, the held thrusts, the last commands, the
# detector's settings, loop state, statistics and work
_TABLE_NDIM = (1, 1, 1, 1, 3, 2, 1, 1, 1, 1, 1, 1, 1, 1, 1)
# step modes (bits)
_ISOLATING, _ROTORS, _FDI = 1, 2, 4
_BUF = L.N_COUT + L.MAX_ROTORS + 4  # a step's output: the law's, the rotor commands, the unallocated wrench


@allocating
def _controller_step(tab, x, ref, buf, t, period, steps, mode):
    """One step of ``Controller``: the law, then the rotor stage's allocation, the law's hook and the detector
    as the simulator's loop runs them (``loop._steps``). ``buf`` (_BUF,) takes the law's output, the rotor
    commands and the unallocated wrench. Returns whether the allocation cut the command."""
    veh = vector(tab, 0)
    cveh = vector(tab, 1)
    cp = vector(tab, 2)
    cs = vector(tab, 3)
    wk = block(tab, 4)
    vw = matrix(tab, 5)
    a_work = vector(tab, 6)
    rf_alloc = vector(tab, 7)
    rf = vector(tab, 8)
    held = vector(tab, 9)
    f_prev = vector(tab, 10)
    d_sim = vector(tab, 11)
    d_lp = vector(tab, 12)
    d_stats = vector(tab, 13)
    d_work = vector(tab, 14)
    out = buf[0 : L.N_COUT]
    f_all = buf[L.N_COUT : L.N_COUT + L.MAX_ROTORS]
    unalloc = buf[L.N_COUT + L.MAX_ROTORS : L.N_COUT + L.MAX_ROTORS + 4]
    n_rot = int(veh[L.VEH_N_ROTORS])
    if mode & _ISOLATING:
        mark_out(t, rf_alloc, n_rot, cveh)  # what a law that flies on after a loss reads
    control_step(x, t, ref, cveh, cp, cs, period, wk, vw, out)
    cut = False
    if mode & _ROTORS:
        for j in range(n_rot):  # a 'hold' rotor keeps the command it had at its onset
            if rf[L.RF_MODE + j] == ROTOR_HOLD and t >= rf[L.RF_ONSET + j] and held[j] != held[j]:
                held[j] = f_prev[j]
        cut = allocate_wrench(out[L.CO_T], out[L.CO_TAU : L.CO_TAU + 3], veh, t, rf_alloc, held, f_prev, f_all, unalloc,
                              a_work)  # fmt: skip
        for j in range(L.MAX_ROTORS):
            f_prev[j] = f_all[j]
        if cut:
            allocated(cp, cs, cveh, period, unalloc)  # the law's hook, as in the simulator
        if mode & _FDI:
            fdi_step(x, t, steps, f_all, d_sim, cveh, d_lp, d_stats, d_work)
    return cut


class Controller:
    """A named controller of the registry, sized by a scenario, stepped from outside.

    ``step`` is meant to be called every ``period`` seconds (the scenario's ``sim.control_dt``):
    the law's derivative estimators and command filter assume it.
    """

    def __init__(self, scenario: Scenario, name: str | None = None):
        self.scenario = as_scenario(scenario).with_controller(name)  # raises for an unknown name
        self.name = name = self.scenario.controller.name  # None: the scenario's controller.name
        s = self.scenario
        self.period = s.sim.control_dt
        self._veh = pack_vehicle(s.vehicle, s.actuators, s.isolates())  # the rotors the allocator drives
        model = s.model_vehicle()
        self._cveh = pack_model(self._veh, model)  # the vehicle as the law knows it
        self._cp = pack_controller(s.controller, self.period, model, s.actuators, controller_spec(name).law,
                                   s.measurement_delay())
        self._ref = pack_reference(s.reference)
        self._rotors = s.actuators.model == "rotors"
        self._cs = np.zeros(N_CSTATE)
        self._wk = np.empty((4, 3, 3))
        self._vw = np.empty((5, 3))
        self._a_work = np.empty(ALLOC_WORK)
        self._rf = pack_rotor_faults(s.faults)  # a rotor leaves the allocation at its onset (actuators.isolate)
        self._held = np.full(L.MAX_ROTORS, np.nan)
        self._f_prev = np.zeros(L.MAX_ROTORS)
        self.n_rotors = s.vehicle.n_rotors
        # the detector of [fdi], as in the simulator, on the states this controller is given (no delay of its
        # own: they are what the caller measured) and the commands it allocates
        self._fdi = self._rotors and s.fdi_on()
        self._detector = Detector(s, self._cveh)
        d = self._detector
        # the rotors out of the allocation: the detector's verdicts, or the scenario's faults (an oracle)
        rf = d.rf if d.isolates else self._rf
        self._tab = addresses.table((self._veh, self._cveh, self._cp, self._cs, self._wk, self._vw, self._a_work, rf,
                                     self._rf, self._held, self._f_prev, d.sim, d._lp, d._stats, d._work),
                                    _TABLE_NDIM)  # fmt: skip
        isolating = self._rotors and self._veh[L.VEH_ISOLATE] != 0.0
        self._mode = (_ISOLATING if isolating else 0) | (_ROTORS if self._rotors else 0) | (_FDI if self._fdi else 0)

    def __repr__(self) -> str:
        rotors = f"{self.n_rotors} rotors" if self._rotors else "ideal actuators"
        fdi = ", detector on" if self._fdi else ""
        return f"Controller({self.name!r}, scenario={self.scenario.name!r}, {rotors}, period={self.period:g} s{fdi})"

    @property
    def detected(self) -> list[tuple[int, float]]:
        """The rotors the detector of [fdi] named so far: (rotor, 1-based; time [s]), in order of time."""
        return self._detector.detected

    @classmethod
    def from_scenario(cls, scenario: Scenario | str, name: str | None = None) -> Controller:
        """The registered controller ``name`` (``vtolftc.control.registry.CONTROLLERS``) with the
        scenario's vehicle, law and actuators."""
        return cls(scenario, name)

    def reset(self) -> None:
        """Forget the law's memory (and the rotors' held thrusts): the next step is a first step."""
        self._cs[:] = 0.0
        self._held[:] = np.nan
        self._f_prev[:] = 0.0
        self._detector.reset()

    def setpoint_at(self, t: float) -> Setpoint:
        """The scenario's own reference at ``t``."""
        r = np.empty(L.N_REFOUT)
        eval_reference(self._ref, float(t), r)
        return Setpoint(
            r[L.RO_P : L.RO_P + 3], r[L.RO_V : L.RO_V + 3], r[L.RO_A : L.RO_A + 3],
            r[L.RO_PSI], r[L.RO_PSI_D], r[L.RO_PSI_DD], r[L.RO_J : L.RO_J + 3], r[L.RO_S : L.RO_S + 3],
        )  # fmt: skip

    def step(self, t: float, state, setpoint: Setpoint | None = None, quat_order: str = "wxyz") -> Command:
        """One control step at time ``t`` [s].

        Args:
            t: time [s]; eta(t) = exp(-alpha t) of the law reads it.
            state: a ``State``, or a (13,) array ``[p, v, q, omega]`` with q in ``quat_order``.
            setpoint: what to track; None tracks the scenario's own reference at ``t``.
            quat_order: "wxyz" (scalar first, vtolftc) or "xyzw" (scalar last: RotorPy, SciPy).
        """
        if quat_order not in QUAT_ORDERS:
            raise ConfigError("quat_order", quat_order, "one of 'wxyz', 'xyzw'")
        if isinstance(t, bool) or not isinstance(t, (int, float, np.floating)) or not math.isfinite(t):
            raise ConfigError("t", t, "a finite time in seconds")
        x = self._state_array(state, quat_order)
        ref = self._setpoint_array(t, setpoint)
        t = float(t)
        buf = np.zeros(_BUF)  # fresh each step: the command's arrays are views of it, the caller's to keep
        d = self._detector
        _controller_step(self._tab, x, ref, buf, t, self.period, d.steps, self._mode)
        if self._fdi:
            d.steps += 1
        out = buf[0 : L.N_COUT]
        flag = int(out[L.CO_FLAG])
        cmd = _new(Command)  # Command(...) without the frozen dataclass's __init__ (slow)
        cmd.__dict__.update(
            thrust=float(out[L.CO_T]),
            torque=out[L.CO_TAU : L.CO_TAU + 3].copy(),
            rotor_thrusts=buf[L.N_COUT : L.N_COUT + self.n_rotors] if self._rotors else None,
            unallocated=buf[L.N_COUT + L.MAX_ROTORS :] if self._rotors else None,
            u_cz_nonpositive=bool(flag & L.FLAG_UCZ),
            barrier_left=bool(flag & L.FLAG_BARRIER),
            force_limited=bool(flag & L.FLAG_FORCE_LIMIT),
            diagnostics=out,
        )
        return cmd

    @staticmethod
    def _state_array(state, quat_order: str) -> np.ndarray:
        """The (N_X,) array of ``state`` (a State or 13 numbers), quaternion w first; ConfigError naming a bad field."""
        if type(state) is State:
            p, v, q, w = state.position, state.velocity, state.quaternion, state.omega
            if _vec(p, 3) and _vec(v, 3) and _vec(q, 4) and _vec(w, 3):
                x = np.empty(L.N_X)
                if _gather_state(p, v, q, w, quat_order == "xyzw", x) == _FAST:
                    return x
            return state.as_array(quat_order)  # says what is wrong, or normalises the quaternion
        if isinstance(state, State):
            return state.as_array(quat_order)
        a = state if _vec(state, L.N_X) else _vector("state", state, L.N_X)
        s = State(a[L.X_P : L.X_P + 3], a[L.X_V : L.X_V + 3], a[L.X_Q : L.X_Q + 4], a[L.X_W : L.X_W + 3])
        return Controller._state_array(s, quat_order)

    def _setpoint_array(self, t, setpoint) -> np.ndarray:
        """The (N_REFOUT,) reference of ``setpoint``, or the scenario's own at ``t`` for None."""
        ref = np.empty(L.N_REFOUT)
        if setpoint is None:
            eval_reference(self._ref, float(t), ref)
            return ref
        if not isinstance(setpoint, Setpoint):
            raise ConfigTypeError("setpoint", setpoint, "a vtolftc.Setpoint or None")
        sp = setpoint
        if (type(sp.yaw) in _REAL and type(sp.yaw_rate) in _REAL and type(sp.yaw_acceleration) in _REAL
                and _vec(sp.position, 3) and _vec(sp.velocity, 3) and _vec(sp.acceleration, 3) and _vec(sp.jerk, 3)
                and _vec(sp.snap, 3)):  # fmt: skip
            if _gather_setpoint(sp.position, sp.velocity, sp.acceleration, sp.jerk, sp.snap, float(sp.yaw),
                                float(sp.yaw_rate), float(sp.yaw_acceleration), ref) == _FAST:  # fmt: skip
                return ref
        return sp.as_array()  # says what is wrong

    def packed(self) -> dict:
        """The arrays this controller steps with, as the simulator packs them (copies): what ``vtolftc export-c``
        writes as numbers. ``veh``: the airframe the allocator drives; ``law_veh``: the vehicle as the law knows
        it; ``cp``: the law's parameters; ``rf``: the rotor faults the allocation takes rotors out for (an
        oracle, ``actuators.isolate``); ``fdi_sim``: the detector's settings; ``fdi_stats0``: its statistics
        before a first step; and the flags ``rotors``, ``fdi``, ``fdi_isolates``."""
        return {
            "veh": self._veh.copy(), "law_veh": self._cveh.copy(), "cp": self._cp.copy(), "rf": self._rf.copy(),
            "fdi_sim": self._detector.sim.copy(), "fdi_stats0": self._detector.stats0.copy(),
            "rotors": bool(self._rotors), "fdi": bool(self._fdi), "fdi_isolates": bool(self._detector.isolates),
        }  # fmt: skip

    def initial_state(self) -> np.ndarray:
        """The scenario's initial state as a (13,) array (quaternion w first)."""
        return initial_state(self.scenario.initial)


def plant_step(
    x,
    thrust: float,
    torque,
    dt: float,
    vehicle: Vehicle | None = None,
    disturbance_force=(0.0, 0.0, 0.0),
    disturbance_torque=(0.0, 0.0, 0.0),
) -> np.ndarray:
    """The plant (4)-(7) advanced by one classical RK4 step of ``dt`` [s] with the wrench held.

    Args:
        x: state (13,) ``[p, v, q (w first), omega]``; not modified.
        thrust: thrust along body z [N]; torque: body torque (3,) [N m]; both as the body receives
            them (apply faults before, if any).
        vehicle: mass, inertia, gravity and rotational drag (the default vehicle of vtolftc if None); the
            rotors' gyroscopic torque and a tilted rotor's body-x/y push are not applied here (they need
            rotor thrusts: ``simulate``).
        disturbance_force: d_f, earth frame [N]; disturbance_torque: d_tau, body frame [N m].
    Returns the new state; the quaternion is renormalised, as in the simulator.
    """
    from ..model.dynamics import rk4_step

    v = vehicle if vehicle is not None else Vehicle()
    if not isinstance(v, Vehicle):
        raise ConfigTypeError("vehicle", vehicle, "a vtolftc.scenario.config.Vehicle record or None")
    if isinstance(dt, bool) or not isinstance(dt, (int, float, np.floating)) or not (0.0 < dt <= 1.0):
        raise ConfigError("dt", dt, "a step in (0, 1] s")
    xs = _vector("x", x, L.N_X).copy()
    if not np.linalg.norm(xs[L.X_Q : L.X_Q + 4]) > 1e-9:
        raise ConfigError("x", x, "a state whose quaternion has nonzero norm")
    wrench = np.empty((3, 4))
    wrench[:, 0] = _vector("thrust", [thrust], 1)[0]
    wrench[:, 1:4] = _vector("torque", torque, 3)
    sig = np.zeros((3, L.N_CH))
    sig[:, L.CH_D_F : L.CH_D_F + 3] = _vector("disturbance_force", disturbance_force, 3)
    sig[:, L.CH_D_TAU : L.CH_D_TAU + 3] = _vector("disturbance_torque", disturbance_torque, 3)
    rk4_step(
        xs, float(dt), pack_vehicle(v), sig, wrench, np.zeros((3, L.MAX_ROTORS)), np.empty((4, L.N_X)),
        np.empty(L.N_X), np.empty((3, 3)), np.empty(6),
    )  # fmt: skip
    return xs
