"""Scenarios as data: TOML files loaded into frozen, validated records.

A scenario has the sections ``vehicle``, ``initial``, ``reference``, ``controller``,
``faults``, ``disturbance`` and ``sim``; every key is declared once below with its type,
default and allowed range, so that an unknown key, a wrong type or a value out of range is
reported with the key, the value and what is allowed (``ConfigError``).

Presets live in ``vtolftc/presets/*.toml``; ``load_scenario`` takes a preset name or a path,
and ``overrides`` in the ``--set dotted.key=value`` form of the CLI.
"""

from __future__ import annotations

import difflib
import json
import math
import tomllib
import warnings
from dataclasses import dataclass, field, fields, make_dataclass, replace
from importlib import resources
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from ..errors import ConfigError, ConfigTypeError, ScenarioNotFound, ScenarioWarning
from ..model.signals import parse_terms
from ..sim import records as L
from .schema import INERTIA_RANGE, Section
from .schema import key as _F

# ---- sections --------------------------------------------------------------------------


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
        choices=("plus", "x"),
        doc="rotor layout: 'plus' (the paper's (12)) or 'x' (RotorPy's numbering); see vtolftc.model.actuators",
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

    @property
    def J(self) -> np.ndarray:
        return _as_matrix(self.inertia)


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
    position: tuple = _F((0.0, 0.0, 0.0), "vec3", doc="p(0) [m]")
    velocity: tuple = _F((0.0, 0.0, 0.0), "vec3", doc="v(0) [m/s]")
    euler: tuple = _F((0.0, 0.0, 0.0), "vec3", doc="gamma(0) = [phi, theta, psi] [rad]")
    omega: tuple = _F((0.0, 0.0, 0.0), "vec3", doc="omega(0) [rad/s], body frame")


@dataclass(frozen=True)
class Reference(Section):
    section: ClassVar[str] = "reference"
    kind: str = _F("hover", "choice", choices=("hover", "circle", "figure8"))
    position: tuple = _F((0.0, 0.0, 5.0), "vec3", doc="hover point [m]")
    radius: float = _F(5.0, "float", lo=0.0, lo_open=False, doc="circle radius [m]")
    rate: float = _F(0.2, "float", doc="angular rate of circle or figure-eight [rad/s]")
    altitude: float = _F(5.0, "float", doc="altitude of circle or figure-eight [m]")
    centre: tuple = _F((0.0, 0.0), "vec2", doc="centre [m]")
    phase: float = _F(0.0, "float", doc="circle phase at t = 0 [rad]")
    amplitude: tuple = _F((5.0, 2.5), "vec2", doc="figure-eight amplitudes (x, y) [m]")
    yaw: str = _F("constant", "choice", choices=("constant", "ramp"))
    yaw_value: float = _F(0.0, "float", doc="psi_r (constant) or psi_r(0) (ramp) [rad]")
    yaw_rate: float = _F(0.0, "float", doc="psi_r' of a ramp [rad/s]")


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
    "sizing": _F(
        "none",
        "choice",
        choices=("none", "airframe"),
        doc="'airframe': the practical law's vehicle-dependent keys not set are derived (vtolftc.scenario.sizing)",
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
    rotor_eps: Any = _F((0.0, 0.0, 0.0, 0.0), "signal4", doc="rotor loss of efficiency of (13)-(14), in [0, 1)")
    rotor_bias: Any = _F((0.0, 0.0, 0.0, 0.0), "signal4", doc="rotor thrust bias f_j,d of (13)-(14) [N]")
    rotor_onset: tuple = _F(
        (), "onsets4", lo=0.0, lo_open=False, doc="onset of each rotor's fault [s] (4); [] = faults.onset for all"
    )
    rotor_mode: tuple = _F(
        ("ok", "ok", "ok", "ok"),
        "choice4",
        choices=("ok", "stuck", "hold", "lost"),
        doc="per rotor from its onset: ok (eps/bias act), stuck at rotor_stuck_value, hold (lock in place), lost",
    )
    rotor_stuck_value: tuple = _F(
        (0.0, 0.0, 0.0, 0.0), "vec4", lo=0.0, lo_open=False, doc="thrust a 'stuck' rotor is locked at [N]"
    )

    def rotor_onsets(self) -> tuple[float, float, float, float]:
        """Each rotor's fault onset: ``rotor_onset``, or ``onset`` for all when it is empty."""
        return tuple(self.rotor_onset) if self.rotor_onset else (self.onset,) * 4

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


@dataclass(frozen=True)
class Actuators(Section):
    section: ClassVar[str] = "actuators"
    model: str = _F(
        "ideal",
        "choice",
        choices=("ideal", "rotors"),
        doc="ideal: the body gets the desired wrench (paper); rotors: allocation, limits and lag of 4 rotors",
    )
    thrust_to_weight: float = _F(
        2.0,
        "float",
        lo=0.0,
        hi=100.0,
        hi_open=False,
        doc="f_max = thrust_to_weight m g / 4 per rotor (model = 'rotors')",
    )
    f_min: float = _F(0.0, "float", lo=0.0, lo_open=False, doc="least thrust of a rotor [N] (model = 'rotors')")
    time_constant: float = _F(
        0.0,
        "float",
        lo=0.0,
        lo_open=False,
        hi=10.0,
        hi_open=False,
        doc="first-order rotor lag [s]; 0 = none (model = 'rotors')",
    )

    def f_max(self, vehicle: Vehicle) -> float:
        return self.thrust_to_weight * vehicle.mass * vehicle.gravity / 4.0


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
    wind: tuple = _F((0.0, 0.0, 0.0), "vec3", doc="steady wind [m/s], earth frame")
    gust_amplitude: tuple = _F((0.0, 0.0, 0.0), "vec3", doc="(1 - cos) gust: its peak [m/s], earth frame")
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
    position_std: tuple = _F((0.0, 0.0, 0.0), "vec3", lo=0.0, lo_open=False, doc="white noise on p [m], per axis")
    velocity_std: tuple = _F((0.0, 0.0, 0.0), "vec3", lo=0.0, lo_open=False, doc="white noise on v [m/s]")
    attitude_std: tuple = _F(
        (0.0, 0.0, 0.0), "vec3", lo=0.0, lo_open=False, doc="a random small body rotation, per axis [rad]"
    )
    rate_std: tuple = _F((0.0, 0.0, 0.0), "vec3", lo=0.0, lo_open=False, doc="white noise on omega [rad/s]")
    gyro_bias: tuple = _F((0.0, 0.0, 0.0), "vec3", doc="constant bias on omega [rad/s]")
    delay: float = _F(
        0.0, "float", lo=0.0, lo_open=False, doc="measurement delay [s], a whole number of control periods (<= 50)"
    )
    seed: float = _F(0.0, "float", lo=0.0, lo_open=False, hi=2.0**53, doc="seed of the noise (a whole number)")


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
    max_pos_err: float = _F(100.0, "float", lo=0.0, doc="stop when |p - p_r| exceeds this [m]")
    max_omega: float = _F(1e4, "float", lo=0.0, doc="stop when |omega| exceeds this [rad/s] (a divergence guard)")
    pitch_margin: float = _F(1e-3, "float", lo=0.0, hi=math.pi / 2, doc="stop when |theta| >= pi/2 - margin [rad]")


SECTIONS = {
    "vehicle": Vehicle,
    "initial": Initial,
    "reference": Reference,
    "controller": ControllerSection,
    "faults": Faults,
    "actuators": Actuators,
    "disturbance": Disturbance,
    "sensors": Sensors,
    "sim": Sim,
}
TOP_KEYS = ("name", "description")


@dataclass(frozen=True)
class Scenario:
    """A whole scenario: every section validated, immutable."""

    name: str = "custom"
    description: str = ""
    vehicle: Vehicle = field(default_factory=Vehicle)
    initial: Initial = field(default_factory=Initial)
    reference: Reference = field(default_factory=Reference)
    controller: ControllerSection = field(default_factory=ControllerSection)
    faults: Faults = field(default_factory=Faults)
    actuators: Actuators = field(default_factory=Actuators)
    disturbance: Disturbance = field(default_factory=Disturbance)
    sensors: Sensors = field(default_factory=Sensors)
    sim: Sim = field(default_factory=Sim)
    sized: tuple = ()  # (key, value, where it came from) of each controller key sizing derived

    def __post_init__(self):
        _check_text("name", self.name, NAME_MAX)
        _check_text("description", self.description, 10_000)
        for sec, cls in SECTIONS.items():
            if not isinstance(getattr(self, sec), cls):
                raise ConfigTypeError(sec, getattr(self, sec), f"a vtolftc.scenario.config.{cls.__name__} record")
        validate(self)

    def warnings(self) -> list[str]:
        """What is legal here but almost surely not meant, one line each (``load_scenario`` warns)."""
        return scenario_warnings(self)

    def model_vehicle(self) -> Vehicle:
        """The vehicle as the controller knows it: ``vehicle`` with ``controller.model_mass`` and
        ``controller.model_inertia`` where they are set (model mismatch); the plant keeps ``vehicle``."""
        c = self.controller
        return model_vehicle(self.vehicle, c.model_mass, c.model_inertia, c.model_inertia_scale)

    def with_controller(self, name: str) -> Scenario:
        """This scenario flown by the named controller of the registry (``vtolftc.control.registry``)."""
        from ..control.registry import controller_params

        c = controller_params(name, self.controller)
        return self if c == self.controller else replace(self, controller=c)  # replace validates again

    def to_dict(self) -> dict:
        """Plain nested dict (TOML-ready) of every value."""
        out: dict = {"name": self.name, "description": self.description}
        for sec in SECTIONS:
            rec = getattr(self, sec)
            out[sec] = {f.name: _plain(getattr(rec, f.name)) for f in fields(rec)}
        return out


NAME_MAX = 200


def _check_text(key: str, v: Any, limit: int) -> None:
    if not isinstance(v, str):
        raise ConfigTypeError(key, v, "a string")
    if len(v) > limit:
        raise ConfigError(key, v, f"a string of at most {limit} characters")
    if key == "name" and (not v or any(ord(ch) < 32 or ord(ch) == 127 for ch in v)):
        raise ConfigError(key, v, "a non-empty name without control characters")
    if "\0" in v:
        raise ConfigError(key, v, "a string without NUL characters")


def _plain(v):
    if isinstance(v, tuple):
        return [_plain(x) for x in v]
    return v


def toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, float) and not math.isfinite(v):
        return "inf" if v > 0 else ("-inf" if v < 0 else "nan")
    return repr(v)


def to_toml(scn: Scenario) -> str:
    """The scenario as a TOML file that ``load_scenario`` reads back to the same Scenario."""
    d = scn.to_dict()
    lines = [f"name = {toml_value(d['name'])}", f"description = {toml_value(d['description'])}"]
    for sec in SECTIONS:
        lines.append(f"\n[{sec}]")
        lines += [f"{k} = {toml_value(v)}" for k, v in d[sec].items()]
    return "\n".join(lines) + "\n"


def all_keys() -> list[str]:
    """Every settable dotted key."""
    keys = list(TOP_KEYS)
    for sec, cls in SECTIONS.items():
        keys += [f"{sec}.{f.name}" for f in fields(cls)]
    return keys


def _suggest(key: str) -> str:
    near = difflib.get_close_matches(key, all_keys(), n=1, cutoff=0.5)
    if not near:
        near = difflib.get_close_matches(key.split(".")[-1], [k.split(".")[-1] for k in all_keys()], n=1)
        near = [k for k in all_keys() if near and k.endswith("." + near[0])][:1]
    return f"a known key (did you mean '{near[0]}'?)" if near else "a known key (see `vtolftc keys`)"


def from_dict(raw: dict, name: str = "custom") -> Scenario:
    """Validate a nested dict (as read from TOML) into a Scenario."""
    if not isinstance(raw, dict):
        raise ConfigError("scenario", raw, "a table of sections")
    kwargs: dict[str, Any] = {"name": name}
    raw, sized = _sized(raw)
    if sized:
        kwargs["sized"] = sized
    for key, value in raw.items():
        if key in TOP_KEYS:
            kwargs[key] = value
        elif key in SECTIONS:
            if not isinstance(value, dict):
                raise ConfigError(key, value, "a table")
            kwargs[key] = _section(key, SECTIONS[key], value)
        else:
            raise ConfigError(key, value, _suggest(key))
    return Scenario(**kwargs)  # validates


def _sized(raw: dict) -> tuple[dict, tuple]:
    """``raw`` with the keys ``controller.sizing = "airframe"`` derives (vtolftc.scenario.sizing) filled in."""
    ctrl = raw.get("controller")
    if not isinstance(ctrl, dict) or ctrl.get("sizing") != "airframe":
        return raw, ()
    if not all(isinstance(raw.get(sec, {}), dict) for sec in ("vehicle", "actuators", "sim")):
        return raw, ()  # from_dict names the section that is not a table
    from ..control.registry import LAWS

    parts = {sec: _section(sec, SECTIONS[sec], raw.get(sec, {})) for sec in ("vehicle", "actuators", "sim")}
    own = _section("controller", ControllerSection, ctrl)
    model = model_vehicle(parts["vehicle"], own.model_mass, own.model_inertia, own.model_inertia_scale)
    derived: dict = {}
    for law in LAWS:  # the laws that size themselves from the airframe
        if law.size is not None:
            derived.update(law.size(own, ctrl, model, parts["actuators"], parts["sim"], parts["vehicle"]))
    out = dict(raw)
    out["controller"] = {**ctrl, **{k: v for k, (v, _) in derived.items()}}
    return out, tuple((k, v, why) for k, (v, why) in derived.items())


def _section(sec: str, cls, raw: dict):
    specs = {f.name: f.metadata["spec"] for f in fields(cls)}
    vals = {}
    for k, v in raw.items():
        key = f"{sec}.{k}"
        if k not in specs:
            raise ConfigError(key, v, _suggest(key))
        vals[k] = specs[k].read(key, v)
    return cls(**vals)


def validate(scn: Scenario) -> None:
    """Checks across keys: the time grid, the initial pitch, the fault ranges over the horizon."""
    s = scn.sim
    _multiple("sim.control_dt", s.control_dt, s.dt, "sim.dt")
    _multiple("sim.log_dt", s.log_dt, s.control_dt, "sim.control_dt")
    if s.control_dt > s.t_final:
        raise ConfigError("sim.control_dt", s.control_dt, f"at most sim.t_final = {s.t_final:g}")
    if s.t_final / s.dt > MAX_STEPS:
        raise ConfigError(
            "sim.dt", s.dt, f"a step giving at most {MAX_STEPS:.0e} steps over sim.t_final = {s.t_final:g}"
        )
    n = round(s.t_final / s.dt)
    if abs(s.t_final / s.dt - n) > 1e-9 * max(1.0, n):
        raise ConfigError(
            "sim.t_final",
            s.t_final,
            f"a whole multiple of sim.dt = {s.dt:g} (a run takes whole steps; e.g. {n * s.dt:.10g} or {(n + 1) * s.dt:.10g})",
        )
    mib = log_bytes(s) / 2**20
    if mib > s.log_limit_mib:
        rows = log_rows(s)
        need = s.log_dt * mib / s.log_limit_mib
        raise ConfigError(
            "sim.log_dt",
            s.log_dt,
            f"a log period that keeps the log within sim.log_limit_mib = {s.log_limit_mib:g} MiB: {rows:,} rows of "
            f"{L.N_LOG} columns need {mib:,.0f} MiB (raise sim.log_dt to about {need:.3g} s, or sim.log_limit_mib)",
        )
    if scn.disturbance.seed != int(scn.disturbance.seed):
        raise ConfigError("disturbance.seed", scn.disturbance.seed, "a whole number >= 0")
    se = scn.sensors
    if se.seed != int(se.seed):
        raise ConfigError("sensors.seed", se.seed, "a whole number >= 0")
    if se.delay > 0.0:
        _multiple("sensors.delay", se.delay, s.control_dt, "sim.control_dt")
        if round(se.delay / s.control_dt) > 50:
            raise ConfigError("sensors.delay", se.delay, f"at most 50 control periods ({50 * s.control_dt:g} s)")
    theta0 = scn.initial.euler[1]
    if abs(theta0) >= math.pi / 2:
        raise ConfigError("initial.euler[1]", theta0, "a pitch in (-pi/2, pi/2)")
    if scn.disturbance.kind in ("constant", "sinusoid"):
        for part in ("force", "torque"):
            for i, v in enumerate(getattr(scn.disturbance, part)):
                if isinstance(v, str):
                    raise ConfigError(f"disturbance.{part}[{i}]", v, f"a number for kind '{scn.disturbance.kind}'")
    from ..control.registry import LAWS

    for law in LAWS:  # each law's checks across its keys
        if law.check is not None:
            law.check(scn)
    a, f = scn.actuators, scn.faults
    if a.model == "rotors":
        f_max = a.f_max(scn.vehicle)
        if a.f_min >= f_max:
            raise ConfigError(
                "actuators.f_min", a.f_min, f"a thrust below f_max = thrust_to_weight m g / 4 = {f_max:.4g} N"
            )
        if a.thrust_to_weight <= 1.0:
            raise ConfigError(
                "actuators.thrust_to_weight", a.thrust_to_weight, "a number > 1 (the rotors must lift m g)"
            )
        for j, (mode, v) in enumerate(zip(f.rotor_mode, f.rotor_stuck_value, strict=True)):
            if mode == "stuck" and not a.f_min <= v <= f_max:
                raise ConfigError(
                    f"faults.rotor_stuck_value[{j}]", v, f"a thrust in [f_min, f_max] = [{a.f_min:g}, {f_max:.4g}] N"
                )
    _efficiency_range(scn)


MAX_STEPS = 5e8  # about 12 minutes of the compiled loop


def log_rows(s: Sim) -> int:
    """Rows of the time-series log of a run of ``s``: one per log_dt, the first and the last."""
    n = round(s.t_final / s.dt)
    return n // round(s.log_dt / s.dt) + 2


def log_bytes(s: Sim) -> int:
    return log_rows(s) * L.N_LOG * 8


def scenario_warnings(scn: Scenario) -> list[str]:
    """Legal settings that are almost surely not what was meant."""
    out = []
    s, f = scn.sim, scn.faults
    wrench = [f.eps, *f.eps_tau, f.T_d, *f.tau_d]
    if any(parse_terms(e, "faults") for e in wrench) and f.onset >= s.t_final:
        out.append(f"faults.onset = {f.onset:g} s is at or after sim.t_final = {s.t_final:g} s: the faults never act")
    for j, t in enumerate(f.rotor_onsets()):
        acts = (
            parse_terms(f.rotor_eps[j], "faults") or parse_terms(f.rotor_bias[j], "faults") or f.rotor_mode[j] != "ok"
        )
        if acts and t >= s.t_final:
            out.append(
                f"rotor {j + 1}'s fault onset {t:g} s is at or after sim.t_final = {s.t_final:g} s: it never acts"
            )
    onset = f.first_onset()
    if onset < s.t_final < onset + 10.0:
        out.append(
            f"the after-fault window [first onset + 10 s, t_final] = [{onset + 10.0:g}, {s.t_final:g}] s is empty: "
            "pos_err_rms_after_fault will be None"
        )
    rows = log_rows(s)
    if rows < 12:
        out.append(f"sim.log_dt = {s.log_dt:g} s keeps only {rows} rows of the time series over {s.t_final:g} s")
    eig = np.sort(np.linalg.eigvalsh(scn.vehicle.J))
    if eig[0] + eig[1] < eig[2] * (1.0 - 5e-2):
        out.append(
            f"vehicle.inertia: principal moments {eig.tolist()} break the triangle inequality "
            "J1 + J2 >= J3 of a rigid body by more than 5 %"
        )
    return out


def _multiple(key: str, value: float, base: float, base_key: str) -> None:
    ratio = value / base
    if abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio) or round(ratio) < 1:
        raise ConfigError(key, value, f"a whole multiple of {base_key} = {base:g}")


def _efficiency_range(scn: Scenario) -> None:
    """Every signal stays finite over the horizon; loss-of-efficiency signals stay in [0, 1) over
    [onset, t_final] (Assumption 1, (13)-(14))."""
    from ..model.signals import SignalBank

    f, d = scn.faults, scn.disturbance
    loe = [("faults.eps", f.eps, f.onset)]
    loe += [(f"faults.eps_tau[{i}]", e, f.onset) for i, e in enumerate(f.eps_tau)]
    loe += [
        (f"faults.rotor_eps[{i}]", e, t) for i, (e, t) in enumerate(zip(f.rotor_eps, f.rotor_onsets(), strict=True))
    ]
    other = [("faults.T_d", f.T_d, f.onset)]
    other += [(f"faults.tau_d[{i}]", e, f.onset) for i, e in enumerate(f.tau_d)]
    other += [
        (f"faults.rotor_bias[{i}]", e, t) for i, (e, t) in enumerate(zip(f.rotor_bias, f.rotor_onsets(), strict=True))
    ]
    if d.kind in ("constant", "expression"):
        other += [(f"disturbance.force[{i}]", e, 0.0) for i, e in enumerate(d.force)]
        other += [(f"disturbance.torque[{i}]", e, 0.0) for i, e in enumerate(d.torque)]
    since = 1.0 if f.clock == "since_onset" else 0.0
    for key, expr, t0 in loe + other:
        terms = parse_terms(expr, key)
        if not terms:
            continue
        times = np.linspace(t0, max(t0, scn.sim.t_final), 4001)
        sv = 0.0 if key.startswith("disturbance") else since
        bank = SignalBank.build([terms], [t0], [sv])
        with np.errstate(over="ignore", invalid="ignore"):
            vals = bank.evaluate(times)[:, 0]
        bad = ~np.isfinite(vals)
        if bad.any():
            k = int(np.argmax(bad))
            raise ConfigError(
                key, expr, f"a signal that stays finite up to sim.t_final; it overflows at t = {times[k]:.4g} s"
            )
        if (key, expr, t0) not in loe:
            continue
        k_lo, k_hi = int(np.argmin(vals)), int(np.argmax(vals))
        if vals[k_lo] < 0.0:
            raise ConfigError(
                key, expr, f"a loss of efficiency in [0, 1); it is {vals[k_lo]:.4g} at t = {times[k_lo]:.4g} s"
            )
        if vals[k_hi] >= 1.0:
            raise ConfigError(
                key, expr, f"a loss of efficiency in [0, 1); it is {vals[k_hi]:.4g} at t = {times[k_hi]:.4g} s"
            )


# ---- files, presets, overrides ----------------------------------------------------------------


def preset_names() -> list[str]:
    """Names of the shipped presets."""
    d = resources.files("vtolftc") / "presets"
    return sorted(p.name[:-5] for p in d.iterdir() if p.name.endswith(".toml"))


def _read_toml(text: str, where: str) -> dict:
    if text.startswith("\ufeff"):  # a UTF-8 byte order mark, as some editors write
        text = text[1:]
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(where, "<file>", f"valid TOML ({exc})") from None


def parse_override(item: str) -> tuple[str, Any]:
    """``dotted.key=value`` with value read as a TOML value (lists as [1,2,3]); else a string."""
    if "=" not in item:
        raise ConfigError("--set", item, "dotted.key=value, e.g. faults.onset=20")
    key, text = item.split("=", 1)
    key, text = key.strip(), text.strip()
    try:
        value = tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        value = text
    if isinstance(value, float) and not math.isfinite(value):
        raise ConfigError(key, value, "a finite number")
    return key, value


def apply_overrides(raw: dict, overrides: list[str] | None) -> dict:
    """A copy of ``raw`` with each ``dotted.key=value`` set; unknown keys suggest the nearest."""
    import copy

    out = copy.deepcopy(raw)
    known = set(all_keys())
    if overrides is None:
        overrides = []
    if isinstance(overrides, str) or not isinstance(overrides, (list, tuple)):
        raise ConfigTypeError("overrides", overrides, "a list of 'dotted.key=value' strings")
    for item in overrides:
        if not isinstance(item, str):
            raise ConfigTypeError("overrides", item, "a 'dotted.key=value' string, e.g. 'faults.onset=20'")
        key, value = parse_override(item)
        if key not in known:
            raise ConfigError(key, value, _suggest(key))
        check_value(key, value)  # each --set on its own: a later one must not hide a bad one
        parts = key.split(".")
        node = out
        for p in parts[:-1]:
            node = node.setdefault(p, {})
        node[parts[-1]] = value
    return out


def check_value(key: str, value: Any) -> None:
    """The value of one dotted key, read as its field reads it (ConfigError if not allowed)."""
    if key in TOP_KEYS:
        _check_text(key, value, NAME_MAX if key == "name" else 10_000)
        return
    sec, name = key.split(".", 1)
    spec = next(f.metadata["spec"] for f in fields(SECTIONS[sec]) if f.name == name)
    spec.read(key, value)


def merge_raw(base: dict, top: dict) -> dict:
    """``top`` over ``base``, table by table (a value in ``top`` replaces the one in ``base``)."""
    out = dict(base)
    for k, v in top.items():
        out[k] = merge_raw(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def _read_scenario_file(scenario: str | Path) -> tuple[dict, str, Path | None]:
    text_name = str(scenario)
    if text_name in preset_names():
        text = (resources.files("vtolftc") / "presets" / f"{text_name}.toml").read_text()
        return _read_toml(text, text_name), text_name, None
    path = Path(text_name)
    if path.is_file():
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise ScenarioNotFound(f"cannot read {path}: {exc}") from None
        return _read_toml(text, str(path)), path.stem, path.parent
    raise ScenarioNotFound(f"'{text_name}' is neither a preset ({', '.join(preset_names())}) nor a TOML file")


MAX_BASE_DEPTH = 32


def _seen_paths(seen: tuple[str, ...]) -> set[str]:
    return {str(Path(s).resolve()) for s in seen if s not in preset_names()}


def load_raw(scenario: str | Path, _seen: tuple[str, ...] = ()) -> tuple[dict, str]:
    """The raw dict of a preset name or a TOML path, and its name.

    A file may start from another scenario with ``base = "paper-a"`` (a preset name, or a
    path relative to the file): its tables are read first and the file's own keys replace
    theirs, key by key.
    """
    raw, name, folder = _read_scenario_file(scenario)
    if "base" in raw:
        base = raw.pop("base")
        if not isinstance(base, str):
            raise ConfigError("base", base, "the name of a preset or the path of a TOML file")
        if folder is not None and base not in preset_names():
            base = str(folder / base)
        if base in _seen or str(Path(base).resolve()) in _seen_paths(_seen):
            raise ConfigError("base", base, "a scenario that does not (indirectly) start from itself")
        if len(_seen) >= MAX_BASE_DEPTH:
            raise ConfigError("base", base, f"a chain of at most {MAX_BASE_DEPTH} base files (this one is deeper)")
        base_raw, _ = load_raw(base, (*_seen, str(scenario)))
        raw = merge_raw(base_raw, raw)
    return raw, name


def load_scenario(scenario: str | Path, overrides: list[str] | None = None) -> Scenario:
    """Load a preset or TOML file, apply ``--set`` overrides, validate.

    Raises ConfigError (or ConfigTypeError) for a value that is not allowed, ScenarioNotFound
    for a name that is neither a preset nor a file; warns (ScenarioWarning) for what is legal
    but almost surely not meant (see ``Scenario.warnings``).
    """
    if not isinstance(scenario, (str, Path)):
        raise ConfigTypeError("scenario", scenario, "a preset name or the path of a TOML file")
    raw, name = load_raw(scenario)
    raw = apply_overrides(raw, overrides)
    scn = from_dict(raw, name=raw.get("name", name) if isinstance(raw.get("name"), str) else name)
    for line in scn.warnings():
        warnings.warn(line, ScenarioWarning, stacklevel=2)
    return scn


def as_scenario(scenario) -> Scenario:
    """A Scenario as it is, or the preset or TOML file it names loaded (``load_scenario``)."""
    if isinstance(scenario, Scenario):
        return scenario
    if isinstance(scenario, (str, Path)):
        return load_scenario(scenario)
    raise ConfigTypeError("scenario", scenario, "a vtolftc.Scenario, a preset name or the path of a TOML file")
