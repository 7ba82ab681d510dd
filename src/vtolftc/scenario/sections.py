"""The sections of a scenario, each a frozen record whose every key is declared once with its type,
default, allowed range and meaning (``schema.key``): ``Vehicle``, ``Initial``, ``Reference``,
``ControllerSection`` (every registered law's keys, vtolftc.control, and the shared model and
sizing keys), ``Faults``, ``Actuators``, ``Disturbance``, ``Sensors``, ``Fdi``, ``Sim``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, make_dataclass, replace
from typing import Any, ClassVar

import numpy as np

from ..base.expressions import parse_terms
from ..base.records import MAX_ROTORS
from ..base.schema import INERTIA_RANGE, Section
from ..base.schema import key as _F
from ..base.windows import SETTLE_S
from ..errors import ConfigError
from ..model.airframe import LAYOUT_NAMES, n_rotors

# Ranges of the mission's and the state's magnitudes: wide enough for any vehicle vtolftc models, narrow
# enough that their squares and products stay finite in float64 (a run refused here would only have
# ended at once with an overflow).
RANGE_POSITION = dict(lo=-1e5, hi=1e5, lo_open=False, hi_open=False, why="a mission within 100 km of the origin")
RANGE_SPEED = dict(lo=-1e3, hi=1e3, lo_open=False, hi_open=False, why="about Mach 3")
RANGE_ANGLE = dict(lo=-1e3, hi=1e3, lo_open=False, hi_open=False, why="angles wrap; |angle| <= 1000 rad")
RANGE_RATE = dict(lo=-1e3, hi=1e3, lo_open=False, hi_open=False, why="ten times a racing quadrotor's flip rate")
RANGE_WIND = dict(lo=-100.0, hi=100.0, lo_open=False, hi_open=False, why="beyond the strongest hurricane gust")


@dataclass(frozen=True)
class Vehicle(Section):
    section: ClassVar[str] = "vehicle"
    mass: float = _F(
        0.85, "float", lo=1e-3, hi=1e3, lo_open=False, hi_open=False, doc="m [kg]", why="a multirotor of 1 g to 1 t"
    )
    inertia: tuple = _F(
        (4.856e-3, 4.856e-3, 8.801e-3),
        "inertia",
        doc=f"J [kg m^2], diagonal or 3x3; principal moments in [{INERTIA_RANGE[0]:g}, {INERTIA_RANGE[1]:g}]",
    )
    gravity: float = _F(
        9.81,
        "float",
        lo=0.1,
        hi=30.0,
        lo_open=False,
        hi_open=False,
        doc="g [m/s^2]",
        why="from a small moon to three Earth gravities",
    )
    arm: float = _F(
        0.225,
        "float",
        lo=1e-3,
        hi=10.0,
        lo_open=False,
        hi_open=False,
        doc="D of (12) [m]; not given by the paper",
        why="rotor arms of 1 mm to 10 m",
    )
    layout: str = _F(
        "plus",
        "choice",
        choices=LAYOUT_NAMES,
        doc="rotor layout: 'plus' (the paper's (12)) or 'x' (RotorPy's numbering), 'hex-plus', 'hex-x', 'octo-plus', "
        "'octo-x' (rotors on a ring of radius arm, counter-clockwise from the front), or 'custom' "
        "(rotor_positions); see vtolftc.model.airframe",
    )
    spin: str = _F(
        "",
        "text",
        doc="each rotor's spin, one letter per rotor: P (drag torque +C f about body z) or N; '' = the layout's "
        "(PNPN, PNPNPN, PNPNPNPN), e.g. 'PPNNPN' for Du et al.'s fault-tolerant hexacopter",
    )
    rotor_positions: tuple = _F(
        (),
        "rows3",
        lo=-10.0,
        hi=10.0,
        lo_open=False,
        hi_open=False,
        doc="layout 'custom': each rotor's position [x, y, z] [m], body frame (x forward, z up), 4 to 8 rotors",
        why="a multirotor within 10 m of its centre",
    )
    rotor_axes: tuple = _F(
        (),
        "rows3",
        lo=-1.0,
        hi=1.0,
        lo_open=False,
        hi_open=False,
        doc="each rotor's thrust axis [x, y, z] in the body frame (normalised; [] = all +z): a tilt or cant; with the "
        "rotor stage its body-x/y push acts on the plant",
    )
    anti_torque: float = _F(
        0.016,
        "float",
        lo=1e-5,
        hi=1.0,
        lo_open=False,
        hi_open=False,
        doc="C of (12) [m]; not given by the paper",
        why="yaw torque per unit rotor thrust; real rotors have about 0.005 to 0.05 m",
    )

    drag_linear: float = _F(
        0.0, "float", lo=0.0, lo_open=False, hi=1e3, doc="linear (rotor) drag against the air [N s/m]; 0 = none"
    )
    drag_area: float = _F(0.0, "float", lo=0.0, lo_open=False, hi=100.0, doc="body Cd A [m^2] (quadratic drag)")
    # what a spinning body feels (a quadrotor that lost a rotor spins in yaw: Mueller and D'Andrea, ICRA 2014)
    rate_drag_linear: tuple = _F(
        (0.0, 0.0, 0.0),
        "vec3",
        lo=0.0,
        lo_open=False,
        hi=10.0,
        hi_open=False,
        doc="rotational drag, linear, per body axis: tau_i = -k_i omega_i [N m s/rad]; 0 = none (the paper's (7)). "
        "Mueller and D'Andrea (ICRA 2014) model the yaw drag so; it sets the yaw rate of a relaxed hover",
    )
    rate_drag_quadratic: tuple = _F(
        (0.0, 0.0, 0.0),
        "vec3",
        lo=0.0,
        lo_open=False,
        hi=10.0,
        hi_open=False,
        doc="rotational drag, quadratic, per body axis: tau_i = -k_i |omega_i| omega_i [N m s^2/rad^2]; 0 = none",
    )
    rotor_inertia: float = _F(
        0.0,
        "float",
        lo=0.0,
        lo_open=False,
        hi=1.0,
        hi_open=False,
        doc="I_r, each rotor's (propeller and motor bell) moment of inertia about its axis [kg m^2]: the rotors' "
        "gyroscopic torque -omega x sum h_j; 0 = none (the paper's (7)). Needs thrust_coefficient and "
        "actuators.model = 'rotors'",
    )
    thrust_coefficient: float = _F(
        0.0,
        "float",
        lo=0.0,
        lo_open=False,
        hi=10.0,
        hi_open=False,
        doc="k_f of f = k_f Omega^2 [N s^2/rad^2]: a rotor's speed from its thrust (RotorPy's k_eta); "
        "0 = not given (only rotor_inertia needs it)",
    )

    def __post_init__(self):
        super().__post_init__()
        _check_rotors(self)

    @property
    def J(self) -> np.ndarray:
        return _as_matrix(self.inertia)

    @property
    def n_rotors(self) -> int:
        """How many rotors the layout has (vtolftc.model.airframe)."""
        return n_rotors(self)


def _check_rotors(v: Vehicle) -> None:
    """The rotor table: positions for 'custom' only, one spin letter and one axis per rotor."""
    if v.layout == "custom" and not v.rotor_positions:
        raise ConfigError("vehicle.rotor_positions", [], "4 to 8 rotor positions [x, y, z] for layout 'custom'")
    if v.layout != "custom" and v.rotor_positions:
        raise ConfigError("vehicle.rotor_positions", [list(r) for r in v.rotor_positions],
                          f"[] for layout '{v.layout}' (its rotors come from arm; layout 'custom' takes a table)")  # fmt: skip
    n = n_rotors(v)
    if not 4 <= n <= MAX_ROTORS:
        raise ConfigError("vehicle.rotor_positions", [list(r) for r in v.rotor_positions], f"4 to {MAX_ROTORS} rotors")
    if v.spin and (len(v.spin) != n or set(v.spin) - {"P", "N"}):
        raise ConfigError("vehicle.spin", v.spin, f"{n} letters P or N, one per rotor (layout '{v.layout}' has {n})")
    if v.layout == "custom" and not v.spin:
        raise ConfigError("vehicle.spin", v.spin, f"{n} letters P or N, one per rotor, for layout 'custom'")
    if v.rotor_axes:
        if len(v.rotor_axes) != n:
            raise ConfigError("vehicle.rotor_axes", [list(r) for r in v.rotor_axes], f"{n} axes, one per rotor, or []")
        for j, a in enumerate(v.rotor_axes):
            norm = math.sqrt(sum(x * x for x in a))
            if not norm > 0.0 or a[2] / norm < 0.5:
                raise ConfigError(f"vehicle.rotor_axes[{j}]", list(a),
                                  "an axis within 60 deg of body +z (a multirotor's thrust is along body z)")  # fmt: skip


def model_vehicle(vehicle: Vehicle, mass: float, inertia: tuple, inertia_scale: float = 1.0) -> Vehicle:
    """``vehicle`` with the controller's model values (0 / () = the plant's), the inertia times ``inertia_scale``."""
    changes: dict[str, Any] = {}
    if mass:
        changes["mass"] = mass
    if inertia:
        changes["inertia"] = inertia
    if inertia_scale != 1.0:
        j = _as_matrix(inertia or vehicle.inertia) * inertia_scale
        changes["inertia"] = tuple(tuple(float(x) for x in row) for row in j)
    return replace(vehicle, **changes) if changes else vehicle


def _as_matrix(inertia) -> np.ndarray:
    arr = np.array(inertia, dtype=float)
    return np.diag(arr) if arr.ndim == 1 else arr


@dataclass(frozen=True)
class Initial(Section):
    section: ClassVar[str] = "initial"
    position: tuple = _F((0.0, 0.0, 0.0), "vec3", doc="p(0) [m]", **RANGE_POSITION)
    velocity: tuple = _F((0.0, 0.0, 0.0), "vec3", doc="v(0) [m/s]", **RANGE_SPEED)
    euler: tuple = _F((0.0, 0.0, 0.0), "vec3", doc="gamma(0) = [phi, theta, psi] [rad]", **RANGE_ANGLE)
    omega: tuple = _F((0.0, 0.0, 0.0), "vec3", doc="omega(0) [rad/s], body frame", **RANGE_RATE)


@dataclass(frozen=True)
class Reference(Section):
    section: ClassVar[str] = "reference"
    kind: str = _F(
        "hover",
        "choice",
        choices=("hover", "circle", "figure8"),
        doc="hover: p_r = position; circle: p_r = [cx + radius cos(rate t + phase), cy + radius sin(rate t + phase), "
        "altitude]; figure8: p_r = [cx + ax sin(rate t), cy + ay sin(2 rate t), altitude] with [ax, ay] = amplitude, "
        "[cx, cy] = centre (docs/design.md, Reference trajectories)",
    )
    position: tuple = _F((0.0, 0.0, 5.0), "vec3", doc="hover point [m]", **RANGE_POSITION)
    radius: float = _F(
        5.0, "float", lo=0.0, lo_open=False, hi=1e5, hi_open=False, doc="circle radius [m]", why=RANGE_POSITION["why"]
    )
    rate: float = _F(0.2, "float", doc="angular rate of circle or figure-eight [rad/s]", **RANGE_RATE)
    altitude: float = _F(5.0, "float", doc="altitude of circle or figure-eight [m]", **RANGE_POSITION)
    centre: tuple = _F((0.0, 0.0), "vec2", doc="centre [m]", **RANGE_POSITION)
    phase: float = _F(0.0, "float", doc="circle phase at t = 0 [rad]", **RANGE_ANGLE)
    amplitude: tuple = _F((5.0, 2.5), "vec2", doc="figure-eight amplitudes (x, y) [m]", **RANGE_POSITION)
    start: float = _F(
        0.0, "float", lo=0.0, hi=1e6, lo_open=False, hi_open=False, why="a time within the longest horizon",
        doc="when the circle or figure-eight sets off [s]; before it the reference holds its starting point "
        "(its velocity steps at start)",
    )
    yaw: str = _F("constant", "choice", choices=("constant", "ramp"))
    yaw_value: float = _F(0.0, "float", doc="psi_r (constant) or psi_r(0) (ramp) [rad]", **RANGE_ANGLE)
    yaw_rate: float = _F(0.0, "float", doc="psi_r' of a ramp [rad/s]", **RANGE_RATE)


# The keys of every law (declared in its module, vtolftc.control) and these, which mean the same
# for every law: the model the law believes (model mismatch) and the sizing from the airframe.
GENERAL_CONTROLLER_KEYS = {
    "model_mass": _F(
        0.0,
        "float",
        lo=0.0,
        hi=1e3,
        lo_open=False,
        hi_open=False,
        doc="the mass the law believes [kg] (model mismatch); 0 = the plant's vehicle.mass",
    ),
    "model_inertia": _F(
        (),
        "inertia_opt",
        doc="the inertia the law believes [kg m^2], diagonal or 3x3 (model mismatch); [] = the plant's",
    ),
    "model_inertia_scale": _F(
        1.0,
        "float",
        lo=0.1,
        hi=10.0,
        lo_open=False,
        hi_open=False,
        doc="multiplies the inertia the law believes (model_inertia, or the plant's): 1.3 = 30 % too large",
    ),
    "name": _F(
        "rftc",
        "text",
        doc="the controller that flies the scenario: a registered name (vtolftc run --help), or a controller "
        "written in Python, module:factory or module:factory(key=value, ...) with literal values; "
        "--controller overrides it, and a run folder's scenario.toml records the one that flew",
    ),
    "sizing": _F(
        "none",
        "choice",
        choices=("none", "airframe"),
        doc="'airframe': the practical law's vehicle-dependent keys not set are derived (vtolftc.control.sizing)",
    ),
}


def _controller_section():
    from ..control.registry import controller_keys

    declared = {**controller_keys(), **GENERAL_CONTROLLER_KEYS}
    return make_dataclass(
        "ControllerSection",
        [(name, Any, fld) for name, fld in declared.items()],
        bases=(Section,),
        frozen=True,
        namespace={
            "section": "controller",
            "__doc__": "The ``[controller]`` section: every registered law's keys (vtolftc.control) and the "
            "model and sizing keys every law shares.",
            "__module__": __name__,
        },
    )


ControllerSection = _controller_section()
Controller = ControllerSection  # the name this record had before the stepping API took it


@dataclass(frozen=True)
class Faults(Section):
    section: ClassVar[str] = "faults"
    onset: float = _F(0.0, "float", lo=0.0, lo_open=False, doc="time the faults switch on [s]")
    clock: str = _F("absolute", "choice", choices=("absolute", "since_onset"), doc="what t means in the expressions")
    eps: Any = _F(0.0, "signal", doc="thrust loss of efficiency eps(t) of (8), in [0, 1)")
    eps_tau: Any = _F((0.0, 0.0, 0.0), "signal3", doc="torque loss of efficiency eps_x,y,z(t) of (9), in [0, 1)")
    T_d: Any = _F(0.0, "signal", doc="thrust bias T_d(t) of (8) [N]")
    tau_d: Any = _F((0.0, 0.0, 0.0), "signal3", doc="torque bias tau_d(t) of (9) [N m]")
    # per rotor: one entry per rotor of the vehicle; [] (the default) is nothing on any rotor
    rotor_eps: Any = _F(
        (), "rotor_signals", doc="rotor loss of efficiency of (13)-(14), in [0, 1), one per rotor; [] = none"
    )
    rotor_bias: Any = _F((), "rotor_signals", doc="rotor thrust bias f_j,d of (13)-(14) [N], one per rotor; [] = none")
    rotor_onset: tuple = _F(
        (), "rotor_onsets", lo=0.0, lo_open=False, doc="onset of each rotor's fault [s], one per rotor; [] = faults.onset for all"
    )
    rotor_mode: tuple = _F(
        (),
        "rotor_choices",
        choices=("ok", "stuck", "hold", "lost"),
        doc="per rotor from its onset: ok (eps/bias act), stuck at rotor_stuck_value, hold (lock in place), lost; "
        "[] = all ok",
    )
    rotor_stuck_value: tuple = _F(
        (), "rotor_values", lo=0.0, lo_open=False, doc="thrust a 'stuck' rotor is locked at [N], one per rotor; [] = 0"
    )

    def rotor_onsets(self) -> tuple[float, ...]:
        """Each rotor's fault onset: ``rotor_onset``, or ``onset`` for all when it is empty."""
        return tuple(self.rotor_onset) if self.rotor_onset else (self.onset,) * len(self.rotor_mode)

    def for_rotors(self, n: int) -> Faults:
        """These faults on a vehicle of ``n`` rotors: each per-rotor key left empty (nothing on any rotor)
        takes n neutral entries; one of another length than n is a ConfigError naming n."""
        changes = {}
        for name, neutral in ROTOR_KEYS.items():
            v = getattr(self, name)
            if len(v) == n or (name == "rotor_onset" and not v):
                continue
            if not v:
                changes[name] = (neutral,) * n
            else:
                raise ConfigError(f"faults.{name}", list(v), f"a list of {n} entries, one per rotor (the vehicle has {n})")
        return replace(self, **changes) if changes else self

    def acts(self) -> bool:
        """Whether any fault acts: a wrench or rotor fault of nonzero size, or a rotor mode other than ok."""
        wrench = [self.eps, *self.eps_tau, self.T_d, *self.tau_d]
        if any(parse_terms(e, "faults") for e in wrench) or any(m != "ok" for m in self.rotor_mode):
            return True
        return any(parse_terms(e, "faults") for e in (*self.rotor_eps, *self.rotor_bias))

    def first_onset(self) -> float:
        """The earliest onset of a fault that acts (``onset`` if none does).

        The after-fault windows of the metrics start here.
        """
        wrench = [self.eps, *self.eps_tau, self.T_d, *self.tau_d]
        times = [self.onset] if any(parse_terms(e, "faults") for e in wrench) else []
        for j, t in enumerate(self.rotor_onsets()):
            acts = parse_terms(self.rotor_eps[j], "faults") or parse_terms(self.rotor_bias[j], "faults")
            if acts or self.rotor_mode[j] != "ok":
                times.append(t)
        return min(times) if times else self.onset


ROTOR_KEYS = {"rotor_eps": 0.0, "rotor_bias": 0.0, "rotor_onset": None, "rotor_mode": "ok", "rotor_stuck_value": 0.0}


@dataclass(frozen=True)
class Actuators(Section):
    section: ClassVar[str] = "actuators"
    model: str = _F(
        "ideal",
        "choice",
        choices=("ideal", "rotors"),
        doc="ideal: the body gets the desired wrench (paper); rotors: allocation, limits and lag of the vehicle's rotors",
    )
    thrust_to_weight: float = _F(
        2.0,
        "float",
        lo=0.0,
        hi=100.0,
        hi_open=False,
        doc="f_max = thrust_to_weight m g / n per rotor, n rotors (model = 'rotors')",
    )
    f_min: float = _F(0.0, "float", lo=0.0, lo_open=False, doc="least thrust of a rotor [N] (model = 'rotors')")
    time_constant: float = _F(
        0.0,
        "float",
        lo=0.0,
        lo_open=False,
        hi=10.0,
        hi_open=False,
        doc="first-order rotor lag [s] spinning up (the command above the thrust); 0 = none (model = 'rotors')",
    )
    time_constant_down: float = _F(
        0.0,
        "float",
        lo=0.0,
        lo_open=False,
        hi=10.0,
        hi_open=False,
        doc="its lag spinning down [s] (the command below the thrust; an ESC without active braking is slower "
        "so); 0 = time_constant (model = 'rotors')",
    )
    isolate: str = _F(
        "auto",
        "choice",
        choices=("auto", "onset", "detection", "never"),
        doc="when a lost, stuck or held rotor leaves the allocation: 'onset' = at its fault's onset, known as the "
        "scenario states it (an oracle: no detection delay); 'detection' = when the detector of [fdi] names it "
        "(fdi.model = 'on'); 'never' = the allocator keeps commanding it; 'auto' = for a vehicle of more than 4 "
        "rotors, or a quadrotor flown by a law that flies on three rotors (ftc), 'detection' with [fdi] on, else "
        "'onset'; 'never' for a quadrotor under any other law (3 rotors cannot hold yaw)",
    )
    allocation_weights: tuple = _F(
        (100.0, 100.0, 100.0, 1.0),
        "vec4w",
        lo=0.0,
        hi=1e6,
        hi_open=False,
        doc="priority of [T, tau_x, tau_y, tau_z] when the wrench does not fit the rotors (any airframe but the "
        "closed-form quadrotors): weights of the allocator's least squares, each per its full range",
    )

    def f_max(self, vehicle: Vehicle) -> float:
        return self.thrust_to_weight * vehicle.mass * vehicle.gravity / n_rotors(vehicle)

    def isolates(self, vehicle: Vehicle, flies_on: bool = False) -> bool:
        """Whether a lost, stuck or held rotor leaves the allocation, at its onset or its detection (``isolate``);
        ``flies_on``: the law flies a quadrotor on three rotors (``Scenario.isolates``)."""
        auto = n_rotors(vehicle) > 4 or flies_on
        return self.isolate in ("onset", "detection") or (self.isolate == "auto" and auto)

    def isolates_at_detection(self, vehicle: Vehicle, fdi_on: bool, flies_on: bool = False) -> bool:
        """Whether the rotors that leave the allocation leave at their detection by ``[fdi]``, not at their onset."""
        return fdi_on and self.isolate in ("detection", "auto") and self.isolates(vehicle, flies_on)


@dataclass(frozen=True)
class Disturbance(Section):
    section: ClassVar[str] = "disturbance"
    kind: str = _F("none", "choice", choices=("none", "constant", "sinusoid", "expression"))
    force: Any = _F((0.0, 0.0, 0.0), "signal3", doc="d_f, earth frame [N]: values, amplitudes or expressions")
    torque: Any = _F((0.0, 0.0, 0.0), "signal3", doc="d_tau, body frame [N m]: values, amplitudes or expressions")
    frequency: float = _F(1.0, "float", lo=0.0, lo_open=False, doc="sinusoid angular frequency [rad/s]")
    phase: float = _F(0.0, "float", doc="sinusoid phase [rad]")
    scale: float = _F(
        1.0, "float", lo=0.0, hi=1e3, lo_open=False, hi_open=False, doc="multiplies every disturbance channel"
    )
    # the air's velocity, felt through vehicle.drag_linear / drag_area (vtolftc.model.wind)
    wind: tuple = _F((0.0, 0.0, 0.0), "vec3", doc="steady wind [m/s], earth frame", **RANGE_WIND)
    gust_amplitude: tuple = _F((0.0, 0.0, 0.0), "vec3", doc="(1 - cos) gust: its peak [m/s], earth frame", **RANGE_WIND)
    gust_start: float = _F(0.0, "float", lo=0.0, lo_open=False, doc="(1 - cos) gust: its start [s]")
    gust_duration: float = _F(0.0, "float", lo=0.0, lo_open=False, doc="(1 - cos) gust: its length [s]; 0 = none")
    turbulence: str = _F(
        "none", "choice", choices=("none", "dryden"), doc="Dryden turbulence (MIL-F-8785C low altitude)"
    )
    dryden_altitude: float = _F(
        10.0, "float", lo=0.0, lo_open=False, hi=300.0, doc="altitude of the Dryden model [m] (low altitude: <= 300 m)"
    )
    dryden_wind6: float = _F(5.0, "float", lo=0.0, lo_open=False, hi=60.0, doc="wind speed at 6 m (20 ft) [m/s]")
    dryden_heading: float = _F(0.0, "float", doc="direction the mean wind blows towards, from +x to +y [rad]")
    seed: float = _F(0.0, "float", lo=0.0, lo_open=False, hi=2.0**53, doc="seed of the turbulence (a whole number)")


@dataclass(frozen=True)
class Sensors(Section):
    """What the controller reads: the exact state (the paper), or a measurement stage."""

    section: ClassVar[str] = "sensors"
    model: str = _F(
        "exact",
        "choice",
        choices=("exact", "noisy"),
        doc="exact: the controller reads the plant state (paper); noisy: noise, gyro bias and delay below",
    )
    position_std: tuple = _F(
        (0.0, 0.0, 0.0), "vec3", lo=0.0, lo_open=False, hi=100.0, hi_open=False, doc="white noise on p [m], per axis"
    )
    velocity_std: tuple = _F(
        (0.0, 0.0, 0.0), "vec3", lo=0.0, lo_open=False, hi=100.0, hi_open=False, doc="white noise on v [m/s]"
    )
    attitude_std: tuple = _F(
        (0.0, 0.0, 0.0), "vec3", lo=0.0, lo_open=False, doc="a random small body rotation, per axis [rad]"
    )
    rate_std: tuple = _F(
        (0.0, 0.0, 0.0), "vec3", lo=0.0, lo_open=False, hi=100.0, hi_open=False, doc="white noise on omega [rad/s]"
    )
    gyro_bias: tuple = _F(
        (0.0, 0.0, 0.0), "vec3", lo=-10.0, hi=10.0, lo_open=False, hi_open=False, doc="constant bias on omega [rad/s]"
    )
    delay: float = _F(
        0.0, "float", lo=0.0, lo_open=False, doc="measurement delay [s], a whole number of control periods (<= 50)"
    )
    gyro_range_dps: float = _F(
        0.0,
        "float",
        lo=0.0,
        lo_open=False,
        hi=1e5,
        hi_open=False,
        doc="the gyro's full-scale range [deg/s]: each measured body rate is clipped to +-range, as a MEMS "
        "gyro's reading saturates (e.g. 2000 for the ICM-20602 class); 0 = unlimited (model = 'noisy')",
    )
    seed: float = _F(0.0, "float", lo=0.0, lo_open=False, hi=2.0**53, doc="seed of the noise (a whole number)")


@dataclass(frozen=True)
class Fdi(Section):
    """Rotor-loss detection and isolation from the measured rates and the rotor commands (vtolftc.model.fdi)."""

    section: ClassVar[str] = "fdi"
    model: str = _F(
        "auto",
        "choice",
        choices=("auto", "off", "on"),
        doc="on: the detector runs at every control step (needs actuators.model = 'rotors'); its verdicts take "
        "rotors out of the allocation where actuators.isolate says (metrics fdi_detected_t, fdi_rotor, fdi_delay_s); "
        "auto: on for a law that flies on after a rotor is lost (ftc) with actuators.model = 'rotors', else off",
    )
    loss_threshold: float = _F(
        0.85,
        "float",
        lo=0.0,
        hi=2.0,
        hi_open=False,
        doc="share of a rotor's expected thrust that must be missing for a detection: a complete loss shows 1; "
        "the worst partial fault of the shipped presets and campaigns about 0.75 (random-faults: 60 % loss and "
        "-0.3 N bias at hover), which is left to the robust law",
    )
    max_share: float = _F(
        1.5,
        "float",
        lo=1.0,
        lo_open=False,
        hi=10.0,
        doc="the largest missing share a rotor lost is taken to show (1 within noise and disturbance): a larger one "
        "means the residual is another rotor's too (the nearest single rotor shows about 1.8 when two adjacent "
        "rotors of an octocopter are lost), and the pairs are fitted",
    )
    baseline_time_constant: float = _F(
        0.5,
        "float",
        lo=0.0,
        lo_open=False,
        hi=100.0,
        doc="the residual's slow baseline, subtracted [s]: what drifts (a disturbance torque such as (47)'s, a "
        "partial fault the robust law carries, a model error) leaves the residual; frozen while a rotor is a "
        "candidate; 0 = none",
    )
    baseline_delay: float = _F(
        0.1,
        "float",
        lo=0.0,
        lo_open=False,
        hi=10.0,
        doc="the baseline follows the residual as it was this long ago [s] (rounded up to 16 samples of whole "
        "control periods): a loss is judged against the residual from before it. Without the delay the baseline "
        "takes in part of the loss's own residual while the filter builds it up, and a loss shows less than it is "
        "(a 90 % loss 0.81); 0 = follows the residual now",
    )
    min_expected: float = _F(
        0.7,
        "float",
        lo=0.0,
        lo_open=False,
        hi=10.0,
        doc="a rotor is judged only while its expected thrust is at least this share of hover thrust per rotor "
        "(a bias weighs more on a rotor commanded little)",
    )
    fit: float = _F(
        0.8,
        "float",
        lo=0.0,
        hi=1.0,
        hi_open=False,
        doc="least share of the torque residual's weighted square the rotor's (or the pair's) column must explain",
    )
    filter_time_constant: float = _F(
        0.02,
        "float",
        lo=0.0,
        hi=1.0,
        hi_open=False,
        doc="the residual's first-order low-pass filter [s]: shorter detects sooner in exact sensors, longer "
        "holds a verdict steady through gyro noise",
    )
    persistence: float = _F(
        0.02,
        "float",
        lo=0.0,
        lo_open=False,
        hi=10.0,
        hi_open=False,
        doc="how long a verdict must hold, control step after control step, before it is a detection [s]",
    )
    arm_time: float = _F(
        1.0,
        "float",
        lo=0.0,
        lo_open=False,
        doc="the detector judges from this time on [s] (its filters settle first, so that a start with a wrong model "
        "names no rotor); a rotor lost well before it may never be named (a warning says so)",
    )


@dataclass(frozen=True)
class Sim(Section):
    section: ClassVar[str] = "sim"
    t_final: float = _F(
        60.0, "float", lo=0.0, hi=1e6, hi_open=False, doc="horizon [s], a whole multiple of dt (no partial step)"
    )
    dt: float = _F(1e-4, "float", lo=0.0, hi=1.0, hi_open=False, doc="RK4 step [s]")
    control_dt: float = _F(
        1e-4, "float", lo=0.0, hi=1.0, hi_open=False, doc="control period, a whole multiple of dt [s]"
    )
    log_dt: float = _F(0.01, "float", lo=0.0, doc="log period, a whole multiple of control_dt [s]")
    log_limit_mib: float = _F(
        1024.0,
        "float",
        lo=0.0,
        doc="largest time-series log a run may keep in memory [MiB]; a run needing more is refused before it starts",
    )
    max_pos_err: float = _F(
        100.0, "float", lo=0.0, hi=1e6, hi_open=False, doc="stop when |p - p_r| exceeds this [m]", why="1000 km"
    )
    max_omega: float = _F(
        1e4,
        "float",
        lo=0.0,
        hi=1e6,
        hi_open=False,
        doc="stop when |omega| exceeds this [rad/s]: a divergence guard (the run is stopped before omega's squares "
        "in (7) overflow), not a physical limit; the default is hundreds of times the yaw rate of a "
        "quadrotor spinning on three rotors (relaxed hover: a few tens of rad/s), so it ends no legitimately spinning flight",
        why="far beyond any rotor-driven body; the squares stay finite",
    )
    pitch_margin: float = _F(1e-3, "float", lo=0.0, hi=math.pi / 2, doc="stop when |theta| >= pi/2 - margin [rad]")


@dataclass(frozen=True)
class Metrics(Section):
    """How a run is judged: the settled window and the recovered verdict (``vtolftc metrics``)."""

    section: ClassVar[str] = "metrics"
    settle_time: float = _F(
        SETTLE_S,
        "float",
        lo=0.0,
        hi=1e6,
        lo_open=False,
        hi_open=False,
        doc="the settled RMS error pos_err_rms_settled is measured over [first fault onset + settle_time, end] [s]: "
        "the time the law is given to recover",
    )
    recovered_rms: float = _F(
        0.1,
        "float",
        lo=0.0,
        hi=1e6,
        hi_open=False,
        doc="a run is recovered when it completed and pos_err_rms_settled < recovered_rms [m]",
    )
