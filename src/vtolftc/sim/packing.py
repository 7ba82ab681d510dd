"""Packing: a Scenario as the flat arrays of ``vtolftc.base.records`` that the compiled loop reads.

``pack_run`` packs one run (a scenario flown by a named controller) into a ``PackedRun``; every
other function packs one section. The controller's parameters are packed by its law
(``vtolftc.control.registry.pack_controller``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..base import records as L
from ..base.windows import SETTLE_S
from ..control.registry import N_CSTATE, pack_controller
from ..control.registry import spec as controller_spec
from ..model import airframe
from ..model.actuators import LAYOUT_MATRIX, LAYOUTS, ROTOR_MODES
from ..model.fdi import pack_fdi
from ..model.references import REFERENCE_KINDS, YAW_KINDS
from ..model.rotation import euler_to_quat
from ..model.sensors import pack_sensors
from ..model.signals import SignalBank, parse_terms
from ..model.wind import pack_wind
from ..scenario.config import Scenario


def pack_vehicle(v, actuators=None, isolate: bool | None = None) -> np.ndarray:
    """The vehicle: mass, inertia, its rotors' effectiveness (``vtolftc.model.airframe``) and, with
    ``actuators.model = 'rotors'``, their limits, lag, isolation (``isolate``: the scenario's
    ``Scenario.isolates()``; None: ``actuators.isolates(v)``) and the allocator's priority."""
    veh = np.zeros(L.N_VEH)
    j = v.J
    veh[L.VEH_MASS] = v.mass
    veh[L.VEH_G] = v.gravity
    veh[L.VEH_J : L.VEH_J + 9] = j.ravel()
    veh[L.VEH_JINV : L.VEH_JINV + 9] = np.linalg.inv(j).ravel()
    veh[L.VEH_ARM] = v.arm
    veh[L.VEH_ANTI_TORQUE] = v.anti_torque
    veh[L.VEH_LAYOUT] = LAYOUTS[v.layout] if airframe.closed_form(v) else LAYOUT_MATRIX
    n = v.n_rotors
    veh[L.VEH_N_ROTORS] = n
    b = airframe.effectiveness(v)
    for i in range(4):
        veh[L.VEH_B + i * L.MAX_ROTORS : L.VEH_B + i * L.MAX_ROTORS + n] = b[i]
    veh[L.VEH_ALLOC_W : L.VEH_ALLOC_W + 4] = 1.0
    veh[L.VEH_ALLOC_S : L.VEH_ALLOC_S + 4] = 1.0
    veh[L.VEH_RATE_DRAG_LIN : L.VEH_RATE_DRAG_LIN + 3] = v.rate_drag_linear
    veh[L.VEH_RATE_DRAG_QUAD : L.VEH_RATE_DRAG_QUAD + 3] = v.rate_drag_quadratic
    veh[L.VEH_RATE_DRAG_ON] = 1.0 if any(v.rate_drag_linear) or any(v.rate_drag_quadratic) else 0.0
    if actuators is not None and actuators.model == "rotors":
        veh[L.VEH_ROTOR_LIMITS] = 1.0
        veh[L.VEH_F_MIN] = actuators.f_min
        veh[L.VEH_F_MAX] = actuators.f_max(v)
        veh[L.VEH_ROTOR_TAU] = actuators.time_constant
        veh[L.VEH_ROTOR_TAU_DOWN] = actuators.time_constant_down or actuators.time_constant
        g = airframe.gyro_vectors(v)  # the rotors' angular momentum needs their thrusts: the rotor stage
        for i in range(3):
            veh[L.VEH_GYRO + i * L.MAX_ROTORS : L.VEH_GYRO + i * L.MAX_ROTORS + n] = g[:, i]
        veh[L.VEH_GYRO_ON] = 1.0 if v.rotor_inertia > 0.0 else 0.0
        lateral = airframe.axes(v)[:, :2]  # a tilted rotor's body-x/y push: the rotor stage's thrusts make it
        for i in range(2):
            veh[L.VEH_LATERAL + i * L.MAX_ROTORS : L.VEH_LATERAL + i * L.MAX_ROTORS + n] = lateral[:, i]
        veh[L.VEH_LATERAL_ON] = 1.0 if airframe.tilted(v) else 0.0
        veh[L.VEH_ISOLATE] = 1.0 if (actuators.isolates(v) if isolate is None else isolate) else 0.0
        veh[L.VEH_ALLOC_W : L.VEH_ALLOC_W + 4] = actuators.allocation_weights
        # each component's scale: what the rotors make of it with every one at f_max in its favour
        veh[L.VEH_ALLOC_S : L.VEH_ALLOC_S + 4] = np.maximum(np.abs(b).sum(axis=1) * veh[L.VEH_F_MAX], 1e-12)
    veh[L.VEH_PLANT_TERMS] = max(veh[L.VEH_RATE_DRAG_ON], veh[L.VEH_GYRO_ON], veh[L.VEH_LATERAL_ON])
    return veh


def pack_reference(r) -> np.ndarray:
    ref = np.zeros(L.N_REF)
    ref[L.REF_KIND] = REFERENCE_KINDS[r.kind]
    a = L.REF_A
    if r.kind == "hover":
        ref[a : a + 3] = r.position
    elif r.kind == "circle":
        ref[a : a + 7] = (r.radius, r.rate, r.altitude, r.centre[0], r.centre[1], r.phase, r.start)
    else:
        ref[a : a + 7] = (r.amplitude[0], r.amplitude[1], r.rate, r.altitude, r.centre[0], r.centre[1], r.start)
    ref[L.REF_YAW_KIND] = YAW_KINDS[r.yaw]
    ref[L.REF_YAW_A : L.REF_YAW_A + 2] = (r.yaw_value, r.yaw_rate)
    return ref


def pack_model(veh: np.ndarray, model) -> np.ndarray:
    """The vehicle record the controller gets: the plant's ``veh`` with the mass and inertia of
    ``model`` (``Scenario.model_vehicle``); ``veh`` itself when they are the plant's."""
    j = model.J
    if model.mass == veh[L.VEH_MASS] and np.array_equal(j.ravel(), veh[L.VEH_J : L.VEH_J + 9]):
        return veh
    out = veh.copy()
    out[L.VEH_MASS] = model.mass
    out[L.VEH_J : L.VEH_J + 9] = j.ravel()
    out[L.VEH_JINV : L.VEH_JINV + 9] = np.linalg.inv(j).ravel()
    return out


def _disturbance_terms(d) -> list[list]:
    chans = []
    for part in (d.force, d.torque):
        for i, v in enumerate(part):
            key = f"disturbance.{'force' if part is d.force else 'torque'}[{i}]"
            if d.kind == "none":
                chans.append([])
            elif d.kind == "sinusoid":
                amp = float(v)
                chans.append([] if amp == 0.0 else [(2, amp, d.frequency, d.phase)])
            else:
                chans.append(parse_terms(v, key))
    if d.scale != 1.0:
        chans = [[(kind, c * d.scale, a, b) for kind, c, a, b in ch] for ch in chans]
    return chans


def build_bank(scn: Scenario) -> SignalBank:
    """Every fault and disturbance channel of the scenario, in the order of ``CH_*``."""
    f = scn.faults
    chans = [parse_terms(f.eps, "faults.eps")]
    chans += [parse_terms(e, f"faults.eps_tau[{i}]") for i, e in enumerate(f.eps_tau)]
    chans += [parse_terms(f.T_d, "faults.T_d")]
    chans += [parse_terms(e, f"faults.tau_d[{i}]") for i, e in enumerate(f.tau_d)]
    chans += _disturbance_terms(scn.disturbance)
    pad = [[]] * (L.MAX_ROTORS - len(f.rotor_eps))  # the channels of rotors the vehicle does not have: none
    chans += [parse_terms(e, f"faults.rotor_eps[{i}]") for i, e in enumerate(f.rotor_eps)] + pad
    chans += [parse_terms(e, f"faults.rotor_bias[{i}]") for i, e in enumerate(f.rotor_bias)] + pad
    since = 1.0 if f.clock == "since_onset" else 0.0
    onset = np.full(L.N_CH, f.onset)
    since_v = np.full(L.N_CH, since)
    onset[L.CH_D_F : L.CH_D_TAU + 3] = 0.0  # disturbances act from t = 0, on absolute time
    since_v[L.CH_D_F : L.CH_D_TAU + 3] = 0.0
    for j, t_j in enumerate(f.rotor_onsets()):
        onset[L.CH_ROTOR_EPS + j] = t_j
        onset[L.CH_ROTOR_BIAS + j] = t_j
    return SignalBank.build(chans, onset, since_v)


def pack_rotor_faults(f) -> np.ndarray:
    """The rotor fault modes (N_RF,): mode, stuck value and onset of each rotor."""
    rf = np.zeros(L.N_RF)
    n = len(f.rotor_mode)
    rf[L.RF_MODE : L.RF_MODE + n] = [ROTOR_MODES[m] for m in f.rotor_mode]
    rf[L.RF_VALUE : L.RF_VALUE + n] = f.rotor_stuck_value
    rf[L.RF_ONSET : L.RF_ONSET + n] = f.rotor_onsets()
    return rf


def rotor_stage_kind(scn: Scenario, bank: SignalBank) -> int:
    """How the desired wrench reaches the body (``records.ROTOR_STAGE_*``)."""
    if scn.actuators.model == "rotors":
        return L.ROTOR_STAGE_ALLOCATE
    lo, hi = L.CH_ROTOR_EPS, L.CH_ROTOR_BIAS + L.MAX_ROTORS
    if bank.start[hi] > bank.start[lo] or any(m != "ok" for m in scn.faults.rotor_mode):
        return L.ROTOR_STAGE_SPLIT
    return L.ROTOR_STAGE_NONE


def pack_sim(s, faults_onset: float, stage_kind: int, settle_time: float = SETTLE_S) -> np.ndarray:
    """The ``[sim]`` section for the loop (``pack_run`` adds the measurement stage and the wind);
    the settled window starts ``settle_time`` after the first fault onset (``metrics.settle_time``)."""
    sim = np.zeros(L.N_SIM)
    sim[L.SIM_DT] = s.dt
    sim[L.SIM_N_STEPS] = round(s.t_final / s.dt)
    sim[L.SIM_CTRL_EVERY] = round(s.control_dt / s.dt)
    sim[L.SIM_LOG_EVERY] = round(s.log_dt / s.dt)
    sim[L.SIM_MAX_POS_ERR] = s.max_pos_err
    sim[L.SIM_MAX_OMEGA] = s.max_omega
    sim[L.SIM_PITCH_LIMIT] = 0.5 * math.pi - s.pitch_margin
    sim[L.SIM_WINDOW_START] = faults_onset + settle_time
    sim[L.SIM_FAULT_ONSET] = faults_onset
    sim[L.SIM_ROTOR_STAGE] = stage_kind
    return sim


def initial_state(init) -> np.ndarray:
    x = np.zeros(L.N_X)
    x[L.X_P : L.X_P + 3] = init.position
    x[L.X_V : L.X_V + 3] = init.velocity
    euler_to_quat(init.euler[0], init.euler[1], init.euler[2], x[L.X_Q : L.X_Q + 4])
    x[L.X_W : L.X_W + 3] = init.omega
    return x


@dataclass
class PackedRun:
    """One run as the compiled loop takes it: every array ``run_loop`` reads, packed from a
    scenario flown by a controller (``pack_run``). ``x`` and ``cs`` are updated in place."""

    x: np.ndarray
    sim: np.ndarray
    veh: np.ndarray
    cveh: np.ndarray
    ref: np.ndarray
    cp: np.ndarray
    cs: np.ndarray
    bank: SignalBank
    rf: np.ndarray
    stage_kind: int

    @property
    def n_steps(self) -> int:
        return int(self.sim[L.SIM_N_STEPS])

    def loop_args(self, log, stats, lp) -> tuple:
        """The arguments of ``run_loop`` but the last (``k_stop``)."""
        return (self.x, self.sim, self.veh, self.cveh, self.ref, self.cp, self.cs,
                *self.bank.head(), self.rf, log, stats, lp)  # fmt: skip


def pack_run(flown: Scenario, controller: str, law: str | None = None) -> PackedRun:
    """``flown`` (a scenario already ``with_controller(controller)``) packed for the loop; ``law``
    names the compiled law when ``controller`` is not a registered name (a Python controller flies
    ``"python"``, ``control/external.py``)."""
    bank = build_bank(flown)
    stage_kind = rotor_stage_kind(flown, bank)
    veh = pack_vehicle(flown.vehicle, flown.actuators, flown.isolates())
    model = flown.model_vehicle()
    law = law or controller_spec(controller).law
    sim = pack_sim(flown.sim, flown.faults.first_onset(), stage_kind, flown.metrics.settle_time)
    pack_sensors(flown.sensors, flown.sim.control_dt, sim)
    pack_fdi(flown, sim)
    pack_wind(flown.disturbance, flown.vehicle, flown.sim.dt, sim)
    return PackedRun(
        x=initial_state(flown.initial),
        sim=sim,
        veh=veh,
        cveh=pack_model(veh, model),
        ref=pack_reference(flown.reference),
        cp=pack_controller(flown.controller, flown.sim.control_dt, model, flown.actuators, law,
                           flown.measurement_delay()),
        cs=np.zeros(N_CSTATE),
        bank=bank,
        rf=pack_rotor_faults(flown.faults),
        stage_kind=stage_kind,
    )
