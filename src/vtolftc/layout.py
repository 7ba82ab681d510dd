"""Index layout of the flat float64 arrays that cross into the compiled kernels.

The kernels take plain arrays (no Python objects) so that a batch of vehicles is the same
arrays with one more leading axis. Every index used by a kernel is named here, once.
The Python side packs frozen parameter records into these arrays (``vtolftc.config``) and
unpacks the logs (``vtolftc.result``).
"""

from __future__ import annotations

# --- plant state x (13,): earth-frame position and velocity, body-to-earth quaternion, body rates
X_P = 0  # p (3) [m]
X_V = 3  # v (3) [m/s]
X_Q = 6  # q = [w, x, y, z] (4)
X_W = 10  # omega (3) [rad/s], body frame
N_X = 13

# --- vehicle parameters (N_VEH,)
VEH_MASS = 0
VEH_G = 1
VEH_J = 2  # J row-major (9)
VEH_JINV = 11  # J^-1 row-major (9)
VEH_ARM = 20  # D of (12) [m]
VEH_ANTI_TORQUE = 21  # C of (12) [m] (yaw torque per unit rotor thrust)
VEH_F_MIN = 22  # rotor thrust limits [N] (vtolftc.actuators)
VEH_F_MAX = 23
VEH_ROTOR_TAU = 24  # rotor time constant [s] (0: no lag)
VEH_ROTOR_LIMITS = 25  # 1: rotor thrusts are limited to [f_min, f_max]
VEH_LAYOUT = 26  # rotor layout: 0 "plus" (12), 1 "x" (vtolftc.actuators)
N_VEH = 27

# --- rotor fault modes (N_RF,), see vtolftc.actuators
RF_MODE = 0  # ROTOR_OK / STUCK / HOLD / LOST (4)
RF_VALUE = 4  # thrust a stuck rotor is locked at [N] (4)
RF_ONSET = 8  # onset of each rotor's fault [s] (4)
N_RF = 12

# --- reference parameters (N_REF,)
REF_KIND = 0
REF_A = 1  # kind-specific numbers, see vtolftc.references
N_REF_ARGS = 10
REF_YAW_KIND = 11
REF_YAW_A = 12  # yaw numbers (3)
N_REF = 15

# reference output (N_REFOUT,): position and its derivatives, yaw and its derivatives
RO_P = 0
RO_V = 3
RO_A = 6
RO_J = 9  # jerk
RO_S = 12  # snap
RO_PSI = 15
RO_PSI_D = 16
RO_PSI_DD = 17
N_REFOUT = 18

# --- time-signal channels (faults and disturbances), see vtolftc.signals
CH_EPS = 0  # thrust loss of efficiency eps(t) of (8)
CH_EPS_TAU = 1  # torque loss of efficiency eps_x, eps_y, eps_z of (9) (3)
CH_T_D = 4  # thrust bias T_d(t) of (8) [N]
CH_TAU_D = 5  # torque bias tau_d(t) of (9) (3) [N m]
CH_D_F = 8  # disturbance force d_f of (5), earth frame (3) [N]
CH_D_TAU = 11  # disturbance torque d_tau of (7), body frame (3) [N m]
CH_ROTOR_EPS = 14  # rotor loss of efficiency of (13)-(14) (4)
CH_ROTOR_BIAS = 18  # rotor thrust bias of (13)-(14) (4) [N]
N_CH = 22

# --- controller parameters (N_CTRL,)
C_KIND = 0  # law code (vtolftc.control.registry.LAW_CODES): which law _control runs
C_CP = 1
C_KP = 2
C_CA = 3
C_KA = 4
C_EPS_BAR = 5
C_EPS_BAR_TAU = 6
C_RHO_P = 7  # (3)
C_RHO_A = 10  # (3)
C_ALPHA = 13
C_DERIV = 14  # 0: finite differences, 1: second-order filter, 2: filtered command (see DERIV_*)
C_FILT_AD = 15  # filter ZOH transition matrix (4, row-major)
C_FILT_BD = 19  # filter ZOH input vector (2)
C_FILT_WN = 21
C_FILT_ZETA = 22
C_UCZ_STOP = 23  # 1: stop the run when u_c,z <= 0, 0: go on
C_BARRIER_SAT = 24  # 0: stop when the barrier of (26) is left; in (0, 1): saturate theta_e there
# practical modifications (vtolftc.control.rftc); each value here turns its modification off
C_ETA_FLOOR_P = 25  # boundary layer of the position loop: eta >= this in (23b)-(23c) (0: off)
C_U_MAX = 26  # |u_c| <= this [m/s^2] after (23) (0: off)
C_U_Z_MIN = 27  # u_c,z >= this [m/s^2] after (23) (used with the tilt limit)
C_TAN_TILT = 28  # |u_c,xy| <= tan(tilt_max) u_c,z after (23) (0: off)
C_KAPPA_A = 29  # per-step gain allowed to each of (28b), (28c): widens their eta per axis (0: off)
C_TORQUE_PERIOD = 30  # time scale of the torque path for kappa_a: control_dt + rotor time constant [s]
C_FILT_RATE = 31  # rate limit of the yaw command filter [rad/s] (0: none)
# the SE(3) law (vtolftc.control.se3), RotorPy's SE3Control gains
C_SE3_KP_POS = 32  # position gain K_p [1/s^2] (3)
C_SE3_KD_POS = 35  # velocity gain K_d [1/s] (3)
C_SE3_KP_ATT = 38  # attitude gain k_R [1/s^2]
C_SE3_KD_ATT = 39  # rate gain k_w [1/s]
# INDI (vtolftc.control.indi): the SE(3) gains above for its outer loops, and its filter
C_INDI_AD = 40  # filter ZOH transition matrix (4, row-major)
C_INDI_BD = 44  # filter ZOH input vector (2)
C_INDI_WN = 46  # filter natural frequency [rad/s]
C_INDI_ZETA = 47  # filter damping
# the PX4-style cascade (vtolftc.control.pid), physical gains
C_PID_KP_POS = 48  # position P [1/s] (3)
C_PID_KP_VEL = 51  # velocity P [1/s] (3)
C_PID_KI_VEL = 54  # velocity I [1/s^2] (3)
C_PID_KP_ATT = 57  # attitude P [1/s] (3)
C_PID_KP_RATE = 60  # rate P [1/s] (3)
C_PID_KI_RATE = 63  # rate I [1/s^2] (3)
C_PID_TILT = 66  # tilt limit of the thrust vector [rad]
C_PID_YAW_W = 67  # share of the yaw error the attitude P corrects at once (tilt priority)
N_CTRL = 68

DERIV_DIFFERENCE = 0
DERIV_FILTER = 1
DERIV_FILTERED_COMMAND = 2  # roll, pitch and yaw commands through the command filter

# --- controller state (N_CSTATE,)
CS_INIT = 0  # 0 before the first control step
CS_GC_PREV = 1  # previous (phi_c, theta_c) (2)
CS_GCD_PREV = 3  # previous finite-difference rates (2)
CS_FILT = 5  # derivative filter states (phi: z1, z2, theta: z1, z2) (4)
CS_CMD = 9  # command filter states (phi: z1, z2, theta: z1, z2, psi: z1, z2) (6)
CS_INDI_INIT = 15  # INDI: 0 before its first step
CS_INDI_W = 16  # INDI: filter of the body rates (x: z1, z2, y: z1, z2, z: z1, z2) (6)
CS_INDI_TAU = 22  # INDI: filter of the actuators' torque, as omega's (6)
CS_INDI_ACT = 28  # INDI: the torque its actuator model produces now (3)
CS_PID_INIT = 31  # PID: 0 before its first step
CS_PID_VI = 32  # PID: velocity error integrator (3)
CS_PID_WI = 35  # PID: rate error integrator (3)
N_CSTATE = 38

# --- controller output (N_COUT,)
CO_T = 0  # desired thrust T_n of (20) [N]
CO_TAU = 1  # desired torque tau_n of (28) (3) [N m]
CO_UC = 4  # force command u_c of (23) (3) [m/s^2]
CO_GC = 7  # attitude command gamma_c (3)
CO_GCD = 10  # its first derivative, as estimated (3)
CO_GCDD = 13  # its second derivative, as estimated (3)
CO_SA = 16  # sliding manifold s_a of (26) (3)
CO_SP = 19  # position manifold s_p (3)
CO_ETA = 22  # eta(t)
CO_KTHETA = 23  # k_theta = pi/2 - |theta_c|
CO_THETA_E = 24  # pitch error theta_e
CO_GAMMA = 25  # measured Euler angles (3)
CO_FLAG = 28  # bit flags FLAG_*: u_c,z <= 0; barrier of (26) left; force command limited
N_COUT = 29

# --- simulation settings (N_SIM,)
S_DT = 0
S_N_STEPS = 1
S_CTRL_EVERY = 2  # control period in integration steps
S_LOG_EVERY = 3  # log period in integration steps
S_MAX_POS_ERR = 4
S_MAX_OMEGA = 5
S_PITCH_LIMIT = 6
S_WINDOW_START = 7  # start of the after-fault RMS window (onset + 10 s)
S_FAULT_ONSET = 8  # start of the after-fault peak window
S_ROTOR_STAGE = 9  # ROTOR_STAGE_*: how the desired wrench reaches the body
N_SIM = 10

ROTOR_STAGE_NONE = 0  # the wrench as commanded, then (8)-(9)
ROTOR_STAGE_SPLIT = 1  # exact inverse of (12), rotor faults, (12) again (no limits, no lag)
ROTOR_STAGE_ALLOCATE = 2  # allocation within rotor limits, rotor lag, rotor faults, (12)

# --- running statistics kept by the kernel over every control step (N_STAT,)
ST_THRUST_MAX = 0
ST_TORQUE_MAX = 1  # (3)
ST_TORQUE_MAX_AFTER_1S = 4  # (3)
ST_UCZ_MIN = 7
ST_THETA_ABS_MAX = 8
ST_SQ_ERR_SUM = 9  # sum of |p_e|^2 over integration steps in the RMS window
ST_SQ_ERR_N = 10
ST_PEAK_AFTER_FAULT = 11
ST_REVERSALS = 12  # cumulative sign changes of tau_n (3)
ST_LAST_SIGN = 15  # (3)
ST_UCZ_BAD_STEPS = 18
ST_UCZ_BAD_FIRST_T = 19
ST_BARRIER_STEPS = 20
ST_BARRIER_FIRST_T = 21
ST_CTRL_STEPS = 22  # control steps counted
ST_SAT_STEPS = 23  # control steps in which the allocator cut something
ST_FORCE_LIMIT_STEPS = 24  # control steps in which a practical force-command limit acted
ST_UNALLOC_MAX = 25  # max |unallocated [T, tau]| (4)
ST_FCMD_MIN = 29  # min of each rotor command (4)
ST_FCMD_MAX = 33  # max of each rotor command (4)
ST_ROTOR_MIN = 37  # min of each rotor thrust as produced, over integration steps (4)
ST_ROTOR_MAX = 41  # max of each rotor thrust as produced (4)
ST_FCMD_MAX_AFTER_FAULT = 45  # max of each rotor command from the fault onset on (4)
ST_FCMD_MIN_AFTER_FAULT = 49  # min of each rotor command from the fault onset on (4)
N_STAT = 53

# --- log row (N_LOG,), one per log instant
L_T = 0
L_P = 1
L_V = 4
L_Q = 7
L_W = 11
L_GAMMA = 14
L_PR = 17
L_VR = 20
L_PSIR = 23
L_T_N = 24
L_TAU_N = 25
L_T_BAR = 28
L_TAU_BAR = 29
L_UC = 32
L_GC = 35
L_GCD = 38
L_GCDD = 41
L_SA = 44
L_SP = 47
L_ETA = 50
L_SIG = 51  # every signal channel (N_CH)
L_REV = 51 + N_CH  # cumulative torque reversals (3)
L_ROTOR = 54 + N_CH  # rotor thrusts as produced (4), zeros without a rotor stage
L_ROTOR_CMD = 58 + N_CH  # rotor commands after allocation (4)
L_UNALLOC = 62 + N_CH  # unallocated wrench [T, tau] (4)
N_LOG = 66 + N_CH


# --- loop state (N_LOOP,): what the compiled loop carries from one segment to the next
def _offsets(*widths: int) -> tuple[int, ...]:
    """Start of each consecutive block of the given widths, then the total width."""
    out, at = [], 0
    for w in widths:
        out.append(at)
        at += w
    return (*out, at)


(
    LP_K,  # next integration step to take (1)
    LP_N_LOG,  # log rows written (1)
    LP_STATUS,  # EXIT_*: EXIT_RUNNING while running; set to EXIT_INTERRUPTED to stop at the next step (1)
    LP_THRUST,  # held desired thrust T_n [N] (1)
    LP_TAU,  # held desired torque tau_n [N m] (3)
    LP_F_CMD,  # held rotor commands [N] (4)
    LP_F_ACT,  # rotor thrusts at the start of the step, after lag [N] (4)
    LP_UNALLOC,  # unallocated [T, tau] of the last allocation (4)
    LP_HELD,  # thrust a 'hold' rotor is locked at, NaN until captured [N] (4)
    LP_COUT,  # the last controller output (N_COUT)
    LP_REFOUT,  # the reference at the current time (N_REFOUT)
    N_LOOP,
) = _offsets(1, 1, 1, 1, 3, 4, 4, 4, 4, N_COUT, N_REFOUT)

# --- exit status codes (see vtolftc.result.ExitStatus)
EXIT_RUNNING = -1
EXIT_COMPLETED = 0
EXIT_NONFINITE = 1
EXIT_OMEGA_LIMIT = 2
EXIT_POSITION_LIMIT = 3
EXIT_PITCH_SINGULAR = 4
EXIT_UCZ_NONPOSITIVE = 5
EXIT_BARRIER_LEFT = 6
EXIT_INTERRUPTED = 7  # stopped from outside (Ctrl-C, SIGTERM, a caller's stop request)

FLAG_UCZ = 1
FLAG_BARRIER = 2
FLAG_FORCE_LIMIT = 4  # a practical limit of the force command acted
