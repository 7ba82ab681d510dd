"""Scenarios as data: TOML files loaded into frozen, validated records.

A scenario has the sections ``vehicle``, ``initial``, ``reference``, ``controller``,
``faults``, ``actuators``, ``disturbance``, ``sensors`` and ``sim`` (``scenario.sections``:
every key declared once with its type, default and allowed range, so that an unknown key, a
wrong type or a value out of range is reported with the key, the value and what is allowed,
``ConfigError``), checked across keys by ``scenario.validation``. This module holds the
``Scenario`` record, its conversion from and to TOML, and the loading of presets and files.

Presets live in ``vtolftc/presets/*.toml``; ``load_scenario`` takes a preset name or a path,
and ``overrides`` in the ``--set dotted.key=value`` form of the CLI.
"""

from __future__ import annotations

import difflib
import json
import math
import tomllib
import warnings
from dataclasses import dataclass, field, fields, replace
from importlib import resources
from pathlib import Path
from typing import Any

from ..base import records as L
from ..base.expressions import parse_terms
from ..errors import ConfigError, ConfigTypeError, ScenarioNotFound, ScenarioWarning
from ..model import airframe
from .sections import (  # noqa: F401 - the sections are importable from here, as before
    GENERAL_CONTROLLER_KEYS,
    Actuators,
    Controller,
    ControllerSection,
    Disturbance,
    Faults,
    Fdi,
    Initial,
    Metrics,
    Reference,
    Sensors,
    Sim,
    Vehicle,
    model_vehicle,
)
from .validation import MAX_STEPS, log_bytes, log_rows, scenario_warnings, validate  # noqa: F401

SECTIONS = {
    "vehicle": Vehicle,
    "initial": Initial,
    "reference": Reference,
    "controller": ControllerSection,
    "faults": Faults,
    "actuators": Actuators,
    "disturbance": Disturbance,
    "sensors": Sensors,
    "fdi": Fdi,
    "sim": Sim,
    "metrics": Metrics,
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
    fdi: Fdi = field(default_factory=Fdi)
    sim: Sim = field(default_factory=Sim)
    metrics: Metrics = field(default_factory=Metrics)
    sized: tuple = ()  # (key, value, where it came from) of each controller key sizing derived

    def __post_init__(self):
        _check_text("name", self.name, NAME_MAX)
        _check_text("description", self.description, 10_000)
        for sec, cls in SECTIONS.items():
            if not isinstance(getattr(self, sec), cls):
                raise ConfigTypeError(sec, getattr(self, sec), f"a vtolftc.scenario.config.{cls.__name__} record")
        # the per-rotor fault keys left at their default take the vehicle's number of rotors
        object.__setattr__(self, "faults", self.faults.for_rotors(self.vehicle.n_rotors))
        validate(self)

    def warnings(self) -> list[str]:
        """What is legal here but almost surely not meant, one line each (``load_scenario`` warns)."""
        return scenario_warnings(self)

    def model_vehicle(self) -> Vehicle:
        """The vehicle as the controller knows it: ``vehicle`` with ``controller.model_mass`` and
        ``controller.model_inertia`` where they are set (model mismatch); the plant keeps ``vehicle``."""
        c = self.controller
        return model_vehicle(self.vehicle, c.model_mass, c.model_inertia, c.model_inertia_scale)

    def measurement_delay(self) -> float:
        """How old [s] the state the controller is given is: ``sensors.delay`` with the noisy measurement stage,
        else 0 (the exact stage hands it the plant's state of now)."""
        return self.sensors.delay if self.sensors.model == "noisy" else 0.0

    def flies_on_rotor_loss(self) -> bool:
        """Whether the scenario's controller flies on after a rotor is lost (``Law.rotor_loss``: ftc)."""
        from ..control.registry import CONTROLLERS, law

        return self.controller.name in CONTROLLERS and law(self.controller.name).rotor_loss

    def fdi_on(self) -> bool:
        """Whether the detector of [fdi] runs (``fdi.model``: 'on', or 'auto' for a law that flies on after a rotor
        is lost, with rotors)."""
        if self.fdi.model == "auto":
            return self.actuators.model == "rotors" and self.flies_on_rotor_loss()
        return self.fdi.model == "on"

    def isolates(self) -> bool:
        """Whether a faulted rotor leaves the allocation (``actuators.isolate``), at its onset or its detection."""
        return self.actuators.isolates(self.vehicle, self.flies_on_rotor_loss())

    def isolates_at_detection(self) -> bool:
        """Whether the rotors that leave the allocation leave at their detection by [fdi], not at their onset."""
        return self.actuators.isolates_at_detection(self.vehicle, self.fdi_on(), self.flies_on_rotor_loss())

    def with_controller(self, name: str | None = None) -> Scenario:
        """This scenario flown by the named controller of the registry (``vtolftc.control.registry``;
        None: its own ``controller.name``), that name recorded in ``controller.name``."""
        from ..control.registry import controller_params

        c = controller_params(self.controller.name if name is None else name, self.controller)
        if c == self.controller:
            return self
        if all(getattr(c, f.name) == getattr(self.controller, f.name) for f in fields(c) if f.name != "name"):
            return self.with_controller_record(c)  # only the (registered) name changed: valid as it is
        return replace(self, controller=c)  # replace validates again

    def with_controller_record(self, c) -> Scenario:
        """This scenario with the ``[controller]`` record ``c``, which differs from its own only in
        ``controller.name`` (already checked): not validated again."""
        import copy

        out = copy.copy(self)
        object.__setattr__(out, "controller", c)
        return out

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
    return f"no such key; did you mean '{near[0]}'?" if near else "no such key (`vtolftc keys` lists every key)"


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
            raise ConfigError(key, value, _suggest_section(key))
    return Scenario(**kwargs)  # validates


def _suggest_section(key: str) -> str:
    """What a top-level name that is no section nor top key may have meant: the nearest section."""
    near = difflib.get_close_matches(key, [*SECTIONS, *TOP_KEYS, "base"], n=1, cutoff=0.5)
    if near:
        return f"no such section or key; did you mean '{near[0]}'?"
    return "no such section or key (sections: " + ", ".join(SECTIONS) + "; keys: " + ", ".join(TOP_KEYS) + ")"


def _sized(raw: dict) -> tuple[dict, tuple]:
    """``raw`` with the keys ``controller.sizing = "airframe"`` derives (vtolftc.control.sizing) filled in."""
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


# a key that is no field of a section: it moves the rotor faults written for rotor 1 to another rotor
ROTOR_INDEX = "faults.rotor_index"
ROTOR_INDEX_DOC = (
    "the rotor (0 to n - 1, n the vehicle's rotors) that gets the rotor faults written for rotor 1 "
    "(faults.rotor_eps[0], rotor_bias[0], rotor_mode[0], rotor_stuck_value[0], rotor_onset[0]), which swap "
    "with that rotor's entries, after every other key is set (--set, or a campaign's [campaign.vary]); refused "
    "where rotor 1 has no fault and another rotor has one"
)
ROTOR_KEYS = ("rotor_eps", "rotor_bias", "rotor_mode", "rotor_stuck_value", "rotor_onset")


def rotor_index(key: str, value: Any) -> int:
    """The value of ``faults.rotor_index`` as a rotor (ConfigError unless an index 0 to MAX_ROTORS - 1;
    ``move_rotor_faults`` checks it against the vehicle's lists)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or value not in range(L.MAX_ROTORS):
        raise ConfigError(key, value, f"a rotor index 0 to {L.MAX_ROTORS - 1} (the rotor that gets rotor 1's faults)")
    return int(value)


def _says_nothing(key: str, entry: Any) -> bool:
    """Whether one entry of a per-rotor fault list puts nothing on its rotor."""
    if key == "rotor_mode":
        return entry == "ok"
    if key == "rotor_stuck_value":
        return not isinstance(entry, bool) and entry == 0
    try:
        return not parse_terms(entry, f"faults.{key}")
    except ConfigError:
        return False


def _writes_a_fault(faults: dict, i: int) -> bool:
    """Whether the raw [faults] table writes a fault for rotor ``i`` (0-based): a loss of efficiency, a bias, or a
    mode other than 'ok'. A value that does not read counts (its own check names it)."""
    for key in ("rotor_eps", "rotor_bias", "rotor_mode"):
        vec = faults.get(key)
        if isinstance(vec, (list, tuple)) and i < len(vec) and not _says_nothing(key, vec[i]):
            return True
    return False


def move_rotor_faults(raw: dict, j: int) -> dict:
    """A copy of ``raw`` whose rotor faults written for rotor 1 have swapped with rotor ``j``'s. Refused where rotor
    1 has none and another rotor has one: the move would take a healthy rotor's entries there (or that fault to
    rotor 1), and a campaign varying the index would fly the same rotor's fault in every run."""
    out = dict(raw)
    faults = dict(out.get("faults", {}))
    if j != 0 and not _writes_a_fault(faults, 0):
        faulted = [i + 1 for i in range(1, L.MAX_ROTORS) if _writes_a_fault(faults, i)]
        if faulted:
            raise ConfigError(
                ROTOR_INDEX, j, f"a rotor to move rotor 1's faults to, and rotor 1 has none (rotor {faulted[0]} has): "
                "write the fault for rotor 1 (faults.rotor_eps[0], rotor_bias[0], rotor_mode[0]) and let "
                f"{ROTOR_INDEX} move it",
            )
    for key in ROTOR_KEYS:
        if key not in faults:  # at its default: nothing on any rotor, nothing to move
            continue
        vec = list(faults[key])
        if not vec:
            continue
        if j >= len(vec):
            raise ConfigError(ROTOR_INDEX, j, f"a rotor index 0 to {len(vec) - 1} (faults.{key} has {len(vec)} entries)")
        vec[0], vec[j] = vec[j], vec[0]
        faults[key] = vec
    out["faults"] = faults
    return out


def _rotor_count(raw: dict) -> int | None:
    """How many rotors the raw ``[vehicle]`` describes (None where it does not read: validation names it)."""
    v = raw.get("vehicle", {})
    if not isinstance(v, dict):
        return None
    layout = v.get("layout", Vehicle.layout)
    if layout == "custom":
        positions = v.get("rotor_positions", [])
        return len(positions) if isinstance(positions, list) else None
    if layout in airframe.RING_LAYOUTS:
        return airframe.RING_LAYOUTS[layout][0]
    return 4 if layout in airframe.QUAD_LAYOUTS else None


def _refit_rotor_lists(before: dict, after: dict, set_here: set[str], source: str) -> dict:
    """``after`` (``before``, called ``source`` in errors, with the keys ``set_here`` set, dotted) where those
    keys changed the number of rotors: every per-rotor list they did not set themselves and that says nothing
    (no fault on any rotor), and a named layout's spin, are taken back to their defaults (``[]``, ``""``: the
    same nothing for the new count), so that a file that starts from a hexacopter and flies an octocopter does
    not restate six zeros as eight. A list that holds a fault cannot be read for other rotors: ConfigError,
    naming it and where it came from."""
    n_was, n_now = _rotor_count(before), _rotor_count(after)
    if n_was is None or n_now is None or n_was == n_now:
        return after
    out = dict(after)
    faults = out.get("faults")
    if isinstance(faults, dict):
        faults = dict(faults)
        for key in ROTOR_KEYS:
            vec = faults.get(key)
            if f"faults.{key}" in set_here or not isinstance(vec, list) or len(vec) != n_was:
                continue
            if key != "rotor_onset" and all(_says_nothing(key, e) for e in vec):
                faults[key] = []
            else:
                raise ConfigError(
                    f"faults.{key}", vec, f"{n_now} entries, one per rotor: these are {source}'s, for its {n_was} "
                    f"rotors; set faults.{key} for the vehicle's {n_now} (or [] for none)",
                )
        out["faults"] = faults
    vehicle = out.get("vehicle")
    if isinstance(vehicle, dict) and "vehicle.spin" not in set_here and vehicle.get("layout") != "custom":
        spin = vehicle.get("spin")
        if isinstance(spin, str) and len(spin) == n_was:
            out["vehicle"] = {**vehicle, "spin": ""}  # the layout's own pattern
    return out


def apply_overrides(raw: dict, overrides: list[str] | None) -> dict:
    """A copy of ``raw`` with each ``dotted.key=value`` set; unknown keys suggest the nearest.
    ``faults.rotor_index`` (``ROTOR_INDEX_DOC``) acts last."""
    import copy

    out = copy.deepcopy(raw)
    known = set(all_keys())
    moved = None
    if overrides is None:
        overrides = []
    if isinstance(overrides, str) or not isinstance(overrides, (list, tuple)):
        raise ConfigTypeError("overrides", overrides, "a list of 'dotted.key=value' strings")
    for item in overrides:
        if not isinstance(item, str):
            raise ConfigTypeError("overrides", item, "a 'dotted.key=value' string, e.g. 'faults.onset=20'")
        key, value = parse_override(item)
        if key == ROTOR_INDEX:
            moved = rotor_index(key, value)
            continue
        if key not in known:
            raise ConfigError(key, value, _suggest(key))
        check_value(key, value)  # each --set on its own: a later one must not hide a bad one
        parts = key.split(".")
        node = out
        for p in parts[:-1]:
            node = node.setdefault(p, {})
        node[parts[-1]] = value
    set_here = {parse_override(item)[0] for item in overrides}
    out = _refit_rotor_lists(raw, out, set_here, raw["name"] if isinstance(raw.get("name"), str) else "the scenario")
    return out if moved is None else move_rotor_faults(out, moved)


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


def _name_of_file(path: Path) -> str:
    """The name a scenario file without a ``name`` of its own takes: its stem, as a name may be (no control
    characters, at most NAME_MAX characters)."""
    return "".join(ch for ch in path.stem if ord(ch) >= 32 and ord(ch) != 127)[:NAME_MAX] or "scenario"


def _read_scenario_file(scenario: str | Path) -> tuple[dict, str, Path | None]:
    text_name = str(scenario)
    if text_name in preset_names():
        text = (resources.files("vtolftc") / "presets" / f"{text_name}.toml").read_text()
        return _read_toml(text, text_name), text_name, None
    path = Path(text_name)
    if path.is_dir() and (path / "scenario.toml").is_file():  # a run folder: the scenario it flew
        path = path / "scenario.toml"
    if path.is_file():
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise ScenarioNotFound(f"cannot read {path}: {exc}") from None
        return _read_toml(text, str(path)), _name_of_file(path), path.parent
    if path.suffix == ".toml" or len(path.parts) > 1:
        where = "it is a folder without a scenario.toml" if path.is_dir() else "no such file"
        raise ScenarioNotFound(f"'{text_name}': {where} (a scenario is a TOML file or a preset: `vtolftc presets`)")
    raise ScenarioNotFound(
        f"'{text_name}': no preset and no file of that name (presets: {', '.join(preset_names())})"
    )


MAX_BASE_DEPTH = 32


def _resolve_base(base: str, folder: Path | None) -> str:
    """A ``base`` as it is read: a preset by its name, a file relative to the file that names it."""
    return base if folder is None or base in preset_names() else str(folder / base)


def _seen_paths(seen: tuple[str, ...]) -> set[str]:
    return {str(Path(s).resolve()) for s in seen if s not in preset_names()}


def load_raw(scenario: str | Path, _seen: tuple[str, ...] = ()) -> tuple[dict, str]:
    """The raw dict of a preset name or a TOML path, and its name.

    A file may start from another scenario with ``base = "paper-a"`` (a preset name, or a
    path relative to the file): its tables are read first and the file's own keys replace
    theirs, key by key.
    """
    raw, name, folder = _read_scenario_file(scenario)
    if folder is not None and "base" not in raw:
        _check_standalone(raw, scenario)
    if "base" in raw:
        base = raw.pop("base")
        if not isinstance(base, str):
            raise ConfigError("base", base, "the name of a preset or the path of a TOML file")
        named = base
        base = _resolve_base(base, folder)
        if base not in preset_names() and not Path(base).is_file():
            near = difflib.get_close_matches(named, preset_names(), n=3, cutoff=0.6)
            hint = f"; did you mean {', '.join(repr(n) for n in near)}?" if near else f" (presets: {', '.join(preset_names())})"
            raise ConfigError("base", named, f"a preset or a TOML file ('{base}' is neither){hint}")
        if base in _seen or str(Path(base).resolve()) in _seen_paths(_seen):
            raise ConfigError("base", base, "a scenario that does not (indirectly) start from itself")
        if len(_seen) >= MAX_BASE_DEPTH:
            raise ConfigError("base", base, f"a chain of at most {MAX_BASE_DEPTH} base files (this one is deeper)")
        base_raw, _ = load_raw(base, (*_seen, str(scenario)))
        own = _own_words(raw, base_raw, name, named)
        raw = _refit_rotor_lists(base_raw, merge_raw(base_raw, own), set(_dotted_keys(own)), named)
    return raw, name


def _dotted_keys(raw: dict) -> list[str]:
    """The keys a raw scenario table sets, dotted, in its order: ``["name", "vehicle.layout", ...]``."""
    out: list[str] = []
    for sec, tab in raw.items():
        out += [f"{sec}.{k}" for k in tab] if isinstance(tab, dict) else [sec]
    return out


def _own_words(own: dict, base_raw: dict, name: str, base: str) -> dict:
    """A file that starts from a base without a ``name`` or ``description`` of its own: named after its
    file (not its base, whose run folders it would share and replace), and described as its base
    with what it sets on top."""
    own = dict(own)
    own.setdefault("name", name)
    if "description" not in own:
        keys = [k for k in _dotted_keys(own) if k not in TOP_KEYS]
        said = base_raw.get("description")
        lead = f"{said} (" if isinstance(said, str) and said else "("
        own["description"] = f"{lead}{name} starts from {base}" + (f" and sets {', '.join(keys)})" if keys else ")")
    return own


def base_chain(scenario: str | Path) -> list[str]:
    """The scenario and the bases it starts from, in order: ``["a.toml", "quad-rotor-fault", ...]``."""
    chain, current, seen = [str(scenario)], scenario, set()
    while len(chain) <= MAX_BASE_DEPTH:
        raw, _, folder = _read_scenario_file(current)
        base = raw.get("base")
        if not isinstance(base, str) or base in seen:
            break
        seen.add(base)
        current = _resolve_base(base, folder)
        chain.append(base)
    return chain


STANDALONE_SECTIONS = ("controller", "sim")  # a file without base must set these


def _check_standalone(raw: dict, path) -> None:
    """A file with no ``base`` flies the bare defaults of every key it does not set, and the bare
    ``[controller]`` and ``[sim]`` are the paper's literal law at a 1e-4 s step, which leaves its
    domain within a minute of hovering (docs/design.md): such a file must set both, as the
    ``scenario.toml`` of every run folder does, or start from a preset. A file with an unknown
    table is left to ``from_dict``, which names the nearest known one."""
    if any(k not in SECTIONS and k not in TOP_KEYS for k in raw):
        return
    missing = [sec for sec in STANDALONE_SECTIONS if sec not in raw]
    if missing:
        allowed = (
            'a preset to start from, e.g. base = "practical-a" (presets: ' + ", ".join(preset_names()) + "), "
            "or a file that sets " + " and ".join(f"[{sec}]" for sec in STANDALONE_SECTIONS) + " itself"
        )
        err = ConfigError(f"{path}: base", None, allowed)
        err.args = (f"{path}: no base and no {' or '.join(f'[{sec}]' for sec in missing)}: give {allowed}",)
        raise err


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
    if overrides and isinstance(raw.get("description"), str) and raw["description"]:
        if not any(o.split("=", 1)[0].strip() == "description" for o in overrides):
            # the preset's words no longer describe the run alone: say what was set on top of them
            raw["description"] = f"{raw['description']} (Then set: {'; '.join(o.strip() for o in overrides)}.)"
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
