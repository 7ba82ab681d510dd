"""The flat float64 records that cross into the compiled kernels, and the index of every field.

The kernels take plain arrays (no Python objects) so that a batch of vehicles is the same
arrays with one more leading axis. Every index used by a kernel is named once: each record is
declared field by field in order, ``NAME = record.field(width)``, so no offset is ever computed
by hand. The Python side packs the scenario's frozen records into these arrays
(``vtolftc.sim.packing``) and unpacks the logs (``vtolftc.sim.result``).

Glossary of the prefixes (one per record):

========= ================================================ ===============================
prefix    record                                           declared in
========= ================================================ ===============================
``X_``    plant state x (N_X,): p, v, q (w first), omega    here
``VEH_``  vehicle (N_VEH,): mass, inertia, rotor geometry   here
``RF_``   rotor fault modes (N_RF,)                         here
``REF_``  reference parameters (N_REF,)                     here
``RO_``   reference output at t (N_REFOUT,): p_r and its    here
          derivatives, psi_r and its derivatives
``CH_``   signal channels (N_CH,): faults, disturbances     here
``C_``    controller parameters (N_CTRL,)                   the header here; the rest in each
                                                            law's module (vtolftc.control)
``CS_``   controller state (N_CSTATE,)                      each law's module
``CO_``   controller output (N_COUT,)                       here
``SIM_``  the [sim] settings the loop reads (N_SIM,)        here
``STAT_`` running statistics of a run (N_STAT,)             here
``LOG_``  one row of the time-series log (N_LOG,)           here
``LOOP_`` what the loop carries between segments (N_LOOP,)  here
``EXIT_`` exit status codes (ExitStatus of sim.result)     here
``FLAG_`` bits of CO_FLAG                                   here
========= ================================================ ===============================

The fields of ``SIM_``, ``STAT_``, ``LOG_`` and ``LOOP_`` were called ``S_``, ``ST_``, ``L_``
and ``LP_`` before; those names are kept as aliases at the end of this module.
"""

from __future__ import annotations

from typing import NamedTuple


class Field(NamedTuple):
    """A named field of a record: where it starts, how wide it is, what it holds."""

    name: str
    offset: int
    width: int  # MAX_ROTORS for a per-rotor field, of which a vehicle of n rotors uses the first n
    unit: str  # its unit and meaning, in words
    per_rotor: bool


class Record:
    """One record's fields in order: ``NAME = rec.field(width)`` gives each its offset, ``rec.size`` the total.

    A field given a ``name`` (and ``unit``) is also listed in ``rec.named``: the log's columns, the
    units of its exports and its per-rotor slicing are derived from that one declaration
    (``vtolftc.sim.result.SERIES``)."""

    def __init__(self, start: int = 0):
        self.size = start
        self.widths: dict[int, int] = {}  # offset -> width of the field there
        self.named: dict[str, Field] = {}

    def field(self, width: int, name: str | None = None, unit: str = "", per_rotor: bool = False) -> int:
        at = self.size
        self.widths[at] = width
        if name is not None:
            self.named[name] = Field(name, at, width, unit, per_rotor)
        self.size += width
        return at


# --- plant state x (13,): earth-frame position and velocity, body-to-earth quaternion, body rates
_x = Record()
X_P = _x.field(3)  # p [m]
X_V = _x.field(3)  # v [m/s]
X_Q = _x.field(4)  # q = [w, x, y, z]
X_W = _x.field(3)  # omega [rad/s], body frame
N_X = _x.size

# --- vehicle parameters (N_VEH,)
MAX_ROTORS = 8  # the most rotors a vehicle may have: every per-rotor field is this wide, the first n used
_veh = Record()
VEH_MASS = _veh.field(1)
VEH_G = _veh.field(1)
VEH_J = _veh.field(9)  # J row-major
VEH_JINV = _veh.field(9)  # J^-1 row-major
VEH_ARM = _veh.field(1)  # D of (12) [m]
VEH_ANTI_TORQUE = _veh.field(1)  # C of (12) [m] (yaw torque per unit rotor thrust)
VEH_F_MIN = _veh.field(1)  # rotor thrust limits [N] (vtolftc.model.actuators)
VEH_F_MAX = _veh.field(1)
VEH_ROTOR_TAU = _veh.field(1)  # rotor time constant [s] (0: no lag), spinning up (the command above the thrust)
VEH_ROTOR_TAU_DOWN = _veh.field(1)  # its time constant spinning down [s] (the command below the thrust)
VEH_ROTOR_LIMITS = _veh.field(1)  # 1: rotor thrusts are limited to [f_min, f_max]
VEH_LAYOUT = _veh.field(1)  # LAYOUT_*: 0 "plus" (12), 1 "x" in closed form, 2 the effectiveness matrix VEH_B
VEH_N_ROTORS = _veh.field(1)  # n, the number of rotors (<= MAX_ROTORS)
VEH_B = _veh.field(4 * MAX_ROTORS)  # effectiveness B (4 x MAX_ROTORS, row-major): rotor thrusts -> [T, tau]
VEH_ISOLATE = _veh.field(1)  # 1: a lost, stuck or held rotor leaves the allocation at its onset (oracle)
VEH_ALLOC_W = _veh.field(4)  # the allocator's priority weights of [T, tau_x, tau_y, tau_z], in its units
VEH_ALLOC_S = _veh.field(4)  # the scale of each of [T, tau_x, tau_y, tau_z] the weights divide [N, N m]
VEH_RATE_DRAG_ON = _veh.field(1)  # 1: the body's rotational drag acts (VEH_RATE_DRAG_*)
VEH_RATE_DRAG_LIN = _veh.field(3)  # its linear coefficient per body axis [N m s/rad]
VEH_RATE_DRAG_QUAD = _veh.field(3)  # its quadratic coefficient per body axis [N m s^2/rad^2]
VEH_GYRO_ON = _veh.field(1)  # 1: the rotors' gyroscopic torque acts (VEH_GYRO)
VEH_GYRO = _veh.field(3 * MAX_ROTORS)  # g_j (3 x MAX_ROTORS, row-major): rotor j's angular momentum is g_j sqrt(f_j) [N m s]
VEH_OUT = _veh.field(MAX_ROTORS)  # 1: rotor j is out of the allocation now (detected, or the oracle): the loop writes it where rotors leave
VEH_LATERAL_ON = _veh.field(1)  # 1: tilted rotors push the body along its x and y (VEH_LATERAL)
VEH_LATERAL = _veh.field(2 * MAX_ROTORS)  # (n_j,x, n_j,y) (2 x MAX_ROTORS, row-major): rotor j's thrust f_j pushes f_j n_j,x, f_j n_j,y along body x, y
VEH_PLANT_TERMS = _veh.field(1)  # 1: any of VEH_RATE_DRAG_ON, VEH_GYRO_ON, VEH_LATERAL_ON (one test a stage for a vehicle with none)
N_VEH = _veh.size

# --- rotor fault modes (N_RF,), see vtolftc.model.actuators
_rf = Record()
RF_MODE = _rf.field(MAX_ROTORS)  # ROTOR_OK / STUCK / HOLD / LOST
RF_VALUE = _rf.field(MAX_ROTORS)  # thrust a stuck rotor is locked at [N]
RF_ONSET = _rf.field(MAX_ROTORS)  # onset of each rotor's fault [s]
N_RF = _rf.size

# --- reference parameters (N_REF,)
N_REF_ARGS = 10  # kind-specific numbers of a reference
_ref = Record()
REF_KIND = _ref.field(1)
REF_A = _ref.field(N_REF_ARGS)  # kind-specific numbers, see vtolftc.model.references
REF_YAW_KIND = _ref.field(1)
REF_YAW_A = _ref.field(3)  # yaw numbers
N_REF = _ref.size

# reference output (N_REFOUT,): position and its derivatives, yaw and its derivatives
_refout = Record()
RO_P = _refout.field(3)
RO_V = _refout.field(3)
RO_A = _refout.field(3)
RO_J = _refout.field(3)  # jerk
RO_S = _refout.field(3)  # snap
RO_PSI = _refout.field(1)
RO_PSI_D = _refout.field(1)
RO_PSI_DD = _refout.field(1)
N_REFOUT = _refout.size

# --- time-signal channels (faults and disturbances), see vtolftc.model.signals
_ch = Record()
CH_EPS = _ch.field(1, "eps", "thrust loss of efficiency")  # thrust loss of efficiency eps(t) of (8)
CH_EPS_TAU = _ch.field(3, "eps_tau", "torque loss of efficiency")  # torque loss of efficiency eps_x, eps_y, eps_z of (9)
CH_T_D = _ch.field(1, "T_d", "thrust bias, N")  # thrust bias T_d(t) of (8) [N]
CH_TAU_D = _ch.field(3, "tau_d", "torque bias, N m")  # torque bias tau_d(t) of (9) [N m]
CH_D_F = _ch.field(3, "d_f", "disturbance force (scenario's, without a user function), N")  # disturbance force d_f of (5), earth frame [N]
CH_D_TAU = _ch.field(3, "d_tau", "disturbance torque (scenario's, without a user function), N m")  # disturbance torque d_tau of (7), body frame [N m]
CH_ROTOR_EPS = _ch.field(MAX_ROTORS, "rotor_eps", "rotor loss of efficiency", per_rotor=True)  # rotor loss of efficiency of (13)-(14)
CH_ROTOR_BIAS = _ch.field(MAX_ROTORS, "rotor_bias", "rotor bias, N", per_rotor=True)  # rotor thrust bias of (13)-(14) [N]
N_CH = _ch.size

# --- controller parameters: the header every law's parameter record starts with. Each law
# declares the rest of its record in its own module (``law_params()``: ``C_*`` names there) and its
# state record (``law_state()``: ``CS_*``); the arrays the loop gets are as long as the longest
# law's (``vtolftc.control.registry.N_CTRL``, ``N_CSTATE``).
_ctrl = Record()
C_KIND = _ctrl.field(1)  # law code (its place in vtolftc.control.registry.LAWS): which law control_step runs
C_UCZ_STOP = _ctrl.field(1)  # 1: the loop stops the run when the law raises FLAG_UCZ, 0: goes on
C_BARRIER_STOP = _ctrl.field(1)  # 1: the loop stops the run when the law raises FLAG_BARRIER, 0: goes on
N_CTRL_HEADER = _ctrl.size


def law_params() -> Record:
    """A law's parameter record: its fields follow the header (``C_KIND`` ...)."""
    return Record(N_CTRL_HEADER)


def law_state() -> Record:
    """A law's state record (``cs``), zero before a run's first step."""
    return Record()


# --- controller output (N_COUT,)
_cout = Record()
CO_T = _cout.field(1)  # desired thrust T_n of (20) [N]
CO_TAU = _cout.field(3)  # desired torque tau_n of (28) [N m]
CO_UC = _cout.field(3)  # force command u_c of (23) [m/s^2]
CO_GC = _cout.field(3)  # attitude command gamma_c
CO_GCD = _cout.field(3)  # its first derivative, as estimated
CO_GCDD = _cout.field(3)  # its second derivative, as estimated
CO_SA = _cout.field(3)  # sliding manifold s_a of (26)
CO_SP = _cout.field(3)  # position manifold s_p
CO_ETA = _cout.field(1)  # eta(t)
CO_KTHETA = _cout.field(1)  # k_theta = pi/2 - |theta_c|
CO_THETA_E = _cout.field(1)  # pitch error theta_e
CO_GAMMA = _cout.field(3)  # measured Euler angles
CO_FLAG = _cout.field(1)  # bit flags FLAG_*: u_c,z <= 0; barrier of (26) left; force command limited
N_COUT = _cout.size

# --- simulation settings (N_SIM,)
_sim = Record()
SIM_DT = _sim.field(1)
SIM_N_STEPS = _sim.field(1)
SIM_CTRL_EVERY = _sim.field(1)  # control period in integration steps
SIM_LOG_EVERY = _sim.field(1)  # log period in integration steps
SIM_MAX_POS_ERR = _sim.field(1)
SIM_MAX_OMEGA = _sim.field(1)
SIM_PITCH_LIMIT = _sim.field(1)
SIM_WINDOW_START = _sim.field(1)  # start of the settled RMS window (onset + metrics.settle_time)
SIM_FAULT_ONSET = _sim.field(1)  # start of the after-fault peak window
SIM_ROTOR_STAGE = _sim.field(1)  # ROTOR_STAGE_*: how the desired wrench reaches the body
SIM_SENSORS = _sim.field(1)  # 1: the controller reads the measurement stage's state, 0: the exact state
SIM_SEED = _sim.field(1)  # seed of the measurement noise
SIM_DELAY = _sim.field(1)  # measurement delay in control periods (<= MAX_DELAY)
SIM_STD = _sim.field(12)  # noise standard deviations: position (3), velocity (3), attitude (3, rad), rates (3)
SIM_GYRO_BIAS = _sim.field(3)  # constant gyro bias [rad/s]
SIM_GYRO_RANGE = _sim.field(1)  # the gyro's full scale [rad/s]: measured rates clip to +-this (0: unlimited)
SIM_WIND_ON = _sim.field(1)  # 1: drag from the air's velocity acts (vtolftc.model.wind)
SIM_DRAG_LIN = _sim.field(1)  # linear (rotor) drag coefficient [N s/m]
SIM_DRAG_QUAD = _sim.field(1)  # 1/2 rho Cd A [kg/m]
SIM_WIND = _sim.field(3)  # steady wind [m/s], earth frame
SIM_GUST = _sim.field(3)  # (1 - cos) gust amplitude [m/s]
SIM_GUST_T0 = _sim.field(1)  # gust start [s]
SIM_GUST_D = _sim.field(1)  # gust duration [s] (0: none)
SIM_TURB_ON = _sim.field(1)  # 1: Dryden turbulence
SIM_TURB_SEED = _sim.field(1)  # its seed
SIM_TURB_AD = _sim.field(25)  # its discrete transition (5 x 5, row-major)
SIM_TURB_LQ = _sim.field(25)  # Cholesky factor of its discrete noise covariance (5 x 5)
SIM_TURB_C = _sim.field(15)  # its output map to (u, v, w) (3 x 5)
SIM_TURB_HEADING = _sim.field(1)  # direction of u, from +x towards +y [rad]
SIM_FDI_ON = _sim.field(1)  # 1: the rotor-loss detector runs at every control step (vtolftc.model.fdi)
SIM_FDI_ISOLATE = _sim.field(1)  # 1: a rotor leaves the allocation at its detection (the detector's verdicts)
SIM_FDI_TAU = _sim.field(1)  # time constant of the residual's low-pass filter [s]
SIM_FDI_THRESHOLD = _sim.field(1)  # fraction of a rotor's expected thrust that must be missing
SIM_FDI_MAX_SHARE = _sim.field(1)  # the largest such fraction a rotor lost is taken to show
SIM_FDI_BASE_TAU = _sim.field(1)  # time constant of the residual's slow baseline [s] (0: none)
SIM_FDI_BASE_EVERY = _sim.field(1)  # the baseline's delay line takes one sample every this many control steps (0: no delay)
SIM_FDI_MIN_EXPECTED = _sim.field(1)  # least expected (filtered) thrust of a rotor judged [N]
SIM_FDI_FIT = _sim.field(1)  # least share of the residual the rotor's column must explain
SIM_FDI_PERSIST = _sim.field(1)  # how long a verdict must hold before it is a detection [s]
SIM_FDI_ARM = _sim.field(1)  # the detector judges from this time on [s]
SIM_FDI_W = _sim.field(3)  # the least squares' weight of each torque axis (vtolftc.model.fdi.axis_weights) [1/(N m)^2]
SIM_FDI_LAG = _sim.field(2)  # the rotors' lag over a control period, spinning up and down: exp(-h / tau)
SIM_FDI_LAG_MEAN = _sim.field(2)  # the same lag's mean over the period: tau / h (1 - exp(-h / tau)); 0 without lag
N_SIM = _sim.size

ROTOR_STAGE_NONE = 0  # the wrench as commanded, then (8)-(9)
ROTOR_STAGE_SPLIT = 1  # exact inverse of (12), rotor faults, (12) again (no limits, no lag)
ROTOR_STAGE_ALLOCATE = 2  # allocation within rotor limits, rotor lag, rotor faults, (12)

# --- running statistics kept by the kernel over every control step (N_STAT,)
_stat = Record()
STAT_THRUST_MAX = _stat.field(1)
STAT_TORQUE_MAX = _stat.field(3)
STAT_TORQUE_MAX_AFTER_1S = _stat.field(3)
STAT_UCZ_MIN = _stat.field(1)
STAT_THETA_ABS_MAX = _stat.field(1)
STAT_SQ_ERR_SUM = _stat.field(1)  # sum of |p_e|^2 over integration steps in the settled window
STAT_SQ_ERR_N = _stat.field(1)
STAT_PEAK_AFTER_FAULT = _stat.field(1)
STAT_DROP_AFTER_FAULT = _stat.field(1)  # largest p_r,z - p_z after the first fault onset [m] (0: never below)
STAT_REVERSALS = _stat.field(3)  # cumulative sign changes of tau_n
STAT_LAST_SIGN = _stat.field(3)
STAT_UCZ_BAD_STEPS = _stat.field(1)
STAT_UCZ_BAD_FIRST_T = _stat.field(1)
STAT_BARRIER_STEPS = _stat.field(1)
STAT_BARRIER_FIRST_T = _stat.field(1)
STAT_CTRL_STEPS = _stat.field(1)  # control steps counted
STAT_SAT_STEPS = _stat.field(1)  # control steps in which the allocator cut something
STAT_FORCE_LIMIT_STEPS = _stat.field(1)  # control steps in which a practical force-command limit acted
STAT_UNALLOC_MAX = _stat.field(4)  # max |unallocated [T, tau]|
STAT_FCMD_MIN = _stat.field(MAX_ROTORS)  # min of each rotor command
STAT_FCMD_MAX = _stat.field(MAX_ROTORS)  # max of each rotor command
STAT_ROTOR_MIN = _stat.field(MAX_ROTORS)  # min of each rotor thrust as produced, over integration steps
STAT_ROTOR_MAX = _stat.field(MAX_ROTORS)  # max of each rotor thrust as produced
STAT_FCMD_MAX_AFTER_FAULT = _stat.field(MAX_ROTORS)  # max of each rotor command from the fault onset on
STAT_FCMD_MIN_AFTER_FAULT = _stat.field(MAX_ROTORS)  # min of each rotor command from the fault onset on
STAT_CTRL_STEPS_AFTER_1S = _stat.field(1)  # control steps from t = 1 s on
STAT_SAT_STEPS_AFTER_1S = _stat.field(1)  # of those, the steps in which the allocator cut something
STAT_DTAU_SQ = _stat.field(3)  # sum of squared increments of tau_n between control steps, from t = 1 s on
STAT_UNALLOC_MAX_AFTER_FAULT = _stat.field(4)  # max |unallocated [T, tau]| from the fault onset on
STAT_FDI_FIRST_T = _stat.field(1)  # time of the detector's first detection [s] (NaN: none)
STAT_FDI_FIRST_ROTOR = _stat.field(1)  # the rotor it named (0-based; NaN: none)
STAT_FDI_N = _stat.field(1)  # rotors detected
STAT_FDI_MASK = _stat.field(1)  # which: the sum of 2^j over the rotors j detected
STAT_FDI_PEAK = _stat.field(1)  # largest missing fraction a well-fitting rotor showed before any detection
N_STAT = _stat.size

# --- log row (N_LOG,), one per log instant
_log = Record()
LOG_T = _log.field(1, "t", "s")
LOG_P = _log.field(3, "p", "m, earth frame")
LOG_V = _log.field(3, "v", "m/s, earth frame")
LOG_Q = _log.field(4, "q", "body-to-earth quaternion [w, x, y, z]")
LOG_W = _log.field(3, "omega", "rad/s, body frame")
LOG_GAMMA = _log.field(3, "gamma", "Z-Y-X Euler angles [phi, theta, psi], rad")
LOG_PR = _log.field(3, "p_r", "m")
LOG_VR = _log.field(3, "v_r", "m/s")
LOG_PSIR = _log.field(1, "psi_r", "rad")
LOG_T_N = _log.field(1, "T_n", "desired thrust (20), N")
LOG_TAU_N = _log.field(3, "tau_n", "desired torque (28), N m")
LOG_T_BAR = _log.field(1, "T_bar", "applied thrust (8), N")
LOG_TAU_BAR = _log.field(3, "tau_bar", "applied torque (9), N m")
LOG_UC = _log.field(3, "u_c", "force command (23), m/s^2")
LOG_GC = _log.field(3, "gamma_c", "attitude command (21), rad")
LOG_GCD = _log.field(3, "gamma_c_dot", "estimated derivative of gamma_c, rad/s")
LOG_GCDD = _log.field(3, "gamma_c_ddot", "estimated second derivative of gamma_c, rad/s^2")
LOG_SA = _log.field(3, "s_a", "sliding manifold (26)")
LOG_SP = _log.field(3, "s_p", "position manifold s_p")
LOG_ETA = _log.field(1, "eta", "eta(t) = exp(-alpha t)")
LOG_SIG = _log.field(N_CH)  # every signal channel
LOG_REV = _log.field(3, "torque_reversals", "cumulative sign changes of tau_n")  # cumulative torque reversals
LOG_ROTOR = _log.field(
    MAX_ROTORS, "rotor_thrust", "rotor thrusts as produced, after lag, faults and limits (rotor stage only), N", True
)  # rotor thrusts as produced, zeros without a rotor stage
LOG_ROTOR_CMD = _log.field(MAX_ROTORS, "rotor_cmd", "rotor commands after allocation (rotor stage only), N", True)  # rotor commands after allocation
LOG_UNALLOC = _log.field(
    4, "unallocated", "desired minus allocated [T, tau_x, tau_y, tau_z] (actuators.model = rotors), N, N m"
)  # unallocated wrench [T, tau]
N_LOG = _log.size


# --- loop state (N_LOOP,): what the compiled loop carries from one segment to the next
_loop = Record()
LOOP_K = _loop.field(1)  # next integration step to take
LOOP_N_LOG = _loop.field(1)  # log rows written
LOOP_STATUS = _loop.field(1)  # EXIT_*: EXIT_RUNNING while running; set to EXIT_INTERRUPTED to stop at the next step
LOOP_THRUST = _loop.field(1)  # held desired thrust T_n [N]
LOOP_TAU = _loop.field(3)  # held desired torque tau_n [N m]
LOOP_F_CMD = _loop.field(MAX_ROTORS)  # held rotor commands [N]
LOOP_F_ACT = _loop.field(MAX_ROTORS)  # rotor thrusts at the start of the step, after lag [N]
LOOP_UNALLOC = _loop.field(4)  # unallocated [T, tau] of the last allocation
LOOP_HELD = _loop.field(MAX_ROTORS)  # thrust a 'hold' rotor is locked at, NaN until captured [N]
LOOP_COUT = _loop.field(N_COUT)  # the last controller output
LOOP_REFOUT = _loop.field(N_REFOUT)  # the reference at the current time
MAX_DELAY = 50  # control periods of measurement delay the loop can hold
FDI_LINE_SLOTS = 16  # samples the rotor-loss detector's baseline delay line holds (fdi.baseline_delay)
LOOP_N_CTRL = _loop.field(1)  # control steps taken
LOOP_TURB = _loop.field(5)  # Dryden turbulence state (u: 1, v: 2, w: 2)
LOOP_MEAS = _loop.field((MAX_DELAY + 1) * N_X)  # the last MAX_DELAY + 1 measurements, a ring
LOOP_FDI_OMEGA = _loop.field(3)  # the detector: the body rates it measured last [rad/s]
LOOP_FDI_ZM = _loop.field(3)  # filtered J domega/dt + omega x J omega [N m]
LOOP_FDI_BASE = _loop.field(3)  # the residual's slow baseline (what drifts: disturbance torques, model errors) [N m]
LOOP_FDI_LINE = _loop.field(FDI_LINE_SLOTS * 3)  # the baseline's delay line: samples of the unfiltered-baseline residual [N m]
LOOP_FDI_LINE_OUT = _loop.field(3)  # what the baseline follows now: the line's oldest sample [N m]
LOOP_FDI_ZF = _loop.field(MAX_ROTORS)  # filtered expected rotor thrusts [N]
LOOP_FDI_FE = _loop.field(MAX_ROTORS)  # expected rotor thrusts (the commands through the rotors' lag) [N]
LOOP_FDI_RING = _loop.field((MAX_DELAY + 1) * MAX_ROTORS)  # their interval means, as old as the measurement
LOOP_FDI_CAND = _loop.field(1)  # the rotor the residual points at now (-1: none)
LOOP_FDI_HOLD = _loop.field(1)  # for how many control steps running it has pointed at it
LOOP_FDI_HELD_CMD = _loop.field(MAX_ROTORS)  # the rotor commands held over the period now ending [N]
LOOP_FDI_RF = _loop.field(N_RF)  # the detector's verdicts as rotor fault modes: LOST from its detection
N_LOOP = _loop.size

# --- exit status codes (see vtolftc.sim.result.ExitStatus)
EXIT_RUNNING = -1
EXIT_COMPLETED = 0
EXIT_NONFINITE = 1
EXIT_OMEGA_LIMIT = 2
EXIT_POSITION_LIMIT = 3
EXIT_PITCH_SINGULAR = 4
EXIT_UCZ_NONPOSITIVE = 5
EXIT_BARRIER_LEFT = 6
EXIT_INTERRUPTED = 7  # stopped from outside (Ctrl-C, SIGTERM, a caller's stop request)
EXIT_CONTROLLER_ERROR = 8  # a controller written in Python failed (sim.callback)

FLAG_UCZ = 1
FLAG_BARRIER = 2
FLAG_FORCE_LIMIT = 4  # a practical limit of the force command acted

# the metrics of a law's internals, read from CO_UC (u_c,z of (23)) and CO_FLAG (the barrier of (26), the
# force command's limit): a law declares which it defines (Law.metrics); the others are None in its runs
LAW_METRICS = (
    "u_cz_min",
    "u_cz_nonpositive_steps",
    "u_cz_nonpositive_first_t",
    "barrier_left_steps",
    "barrier_left_first_t",
    "force_limit_fraction",
)

LOG_WIDTHS = _log.widths  # the width of each log field, by its first column
CH_WIDTHS = _ch.widths  # the width of each signal group, by its first channel


def stats_of_older(stats) -> list[float]:
    """Statistics a run folder of an older version holds, in today's layout (N_STAT,): before 0.3 every
    per-rotor field was 4 wide, and statistics added since are missing (0 here, as a fresh record's)."""
    if len(stats) == N_STAT:
        return list(stats)
    out = [0.0] * N_STAT
    at = 0
    for offset, width in _stat.widths.items():
        old = 4 if width == MAX_ROTORS else width
        for i in range(min(old, max(len(stats) - at, 0))):
            out[offset + i] = float(stats[at + i])
        at += old
    return out


def log_series() -> dict[str, Field]:
    """Every named column group of a log row, in order (the signal channels' groups in place of
    ``LOG_SIG``), each at its log offset: what ``vtolftc.sim.result.SERIES`` serves and exports."""
    out: dict[str, Field] = {}
    for name, fl in _log.named.items():
        out[name] = fl
        if name == "eta":  # LOG_SIG follows: the channels, each group named in its own record
            out.update({n: c._replace(offset=LOG_SIG + c.offset) for n, c in _ch.named.items()})
    return out


# the names the SIM_, STAT_, LOG_ and LOOP_ fields had before (S_, ST_, L_, LP_), for code written
# against them: read through the module's __getattr__, each with a DeprecationWarning naming the new one
_OLD_PREFIXES = {"SIM_": "S_", "STAT_": "ST_", "LOG_": "L_", "LOOP_": "LP_"}
_NEW_OF_OLD = {old: new for new, old in _OLD_PREFIXES.items()}


def __getattr__(name: str):
    for old in sorted(_NEW_OF_OLD, key=len, reverse=True):  # ST_ before S_
        if name.startswith(old):
            new = _NEW_OF_OLD[old] + name[len(old) :]
            if new in globals() and new != "LOG_WIDTHS":
                import warnings

                warnings.warn(f"vtolftc records: {name} is now {new}", DeprecationWarning, stacklevel=2)
                return globals()[new]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
