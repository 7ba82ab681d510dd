"""Fault campaigns: thousands of sampled scenarios, flown by the batch engine, kept in Parquet.

A campaign spec is TOML::

    base = "quad-rotor-fault"           # any preset or scenario file
    [campaign]
    name = "random-faults"
    runs = 1000                          # samples (per grid point, when there is a grid)
    seed = 7
    controllers = ["rftc", "baseline"]
    recovered_rms = 0.1                  # [m] completed and settled RMS below it: recovered
                                         # (default: the base's metrics.recovered_rms)
    set = ["sim.log_dt=0.05"]            # --set lines applied to every run
    [campaign.vary]
    "faults.onset" = { uniform = [10, 50] }
    "faults.rotor_eps[0]" = { uniform = [0, 0.6] }      # one component of a vector
    "faults.eps_tau" = { linspace = [0, 0.8, 15] }      # a whole vector: every component
    "controller.model_mass" = { normal = [0.85, 0.05], truncate = [0.7, 1.0] }
    "faults.rotor_index" = { choice = [0, 1, 2, 3] }    # rotor 1's faults go to this rotor

Distributions: ``uniform = [lo, hi]``, ``normal = [mu, sigma]`` (``truncate = [lo, hi]``
optional), ``loguniform = [lo, hi]``, ``choice = [...]``, ``integers = [lo, hi]`` (a whole number, both ends
included: a seed per run); grids: ``linspace = [lo, hi, n]``,
``values = [...]``. The product of the grids is the map; every grid point gets ``runs`` samples
of the random keys. Run i's parameters depend only on (seed, i), so any number of threads or
chunks gives the same rows, and every controller flies the same sampled scenarios (paired).

Storage under the output folder: ``campaign.json`` (the spec, its hash, the run count),
``chunks/chunk-NNNNNN.parquet`` (one row per run and controller: run id, seed, each varied
key, every ``metrics()`` key), each written under a temporary name and renamed into place. A
rerun into the folder flies only the chunks that are missing (a corrupt chunk is named and
flown again); a folder that holds another spec is refused.
"""

from __future__ import annotations

import difflib
import functools
import hashlib
import itertools
import json
import math
import os
import re
import time
import tomllib
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from ..base.outputs import TMP_PREFIX, acquire_lock, atomic_path, held_outputs, write_text
from ..base.records import MAX_ROTORS
from ..errors import ConfigError, OutputError, ScenarioNotFound
from ..scenario.config import ROTOR_INDEX, all_keys, apply_overrides, from_dict, load_raw, merge_raw, toml_value
from ..sim.callback import is_import_path, load_controller

RANDOM = ("uniform", "normal", "loguniform", "choice", "integers")
GRIDS = ("linspace", "values")
FORMAT = 1
TIMING_KEYS = ("wall_time_s", "steps_per_s", "compile_time_s")
_INDEXED = re.compile(r"^([a-z_]+\.[a-z_0-9]+)\[(\d+)\]$")


@dataclass(frozen=True)
class Vary:
    """One varied key: ``key`` (dotted), ``index`` (a vector component, or None for the whole
    value), the distribution ``kind`` and its ``args``."""

    key: str
    index: int | None
    kind: str
    args: tuple
    truncate: tuple | None = None

    @property
    def name(self) -> str:
        return self.key if self.index is None else f"{self.key}[{self.index}]"

    @property
    def grid(self) -> tuple:
        if self.kind == "linspace":
            lo, hi, n = self.args
            return tuple(float(v) for v in np.linspace(lo, hi, int(n)))
        return tuple(self.args)

    def sample(self, rng: np.random.Generator):
        a = self.args
        if self.kind == "uniform":
            return float(rng.uniform(a[0], a[1]))
        if self.kind == "loguniform":
            return float(math.exp(rng.uniform(math.log(a[0]), math.log(a[1]))))
        if self.kind == "choice":
            return a[int(rng.integers(len(a)))]
        if self.kind == "integers":
            return int(rng.integers(a[0], a[1] + 1))
        for _ in range(10_000):  # normal, truncated by rejection
            v = float(rng.normal(a[0], a[1]))
            if self.truncate is None or self.truncate[0] <= v <= self.truncate[1]:
                return v
        raise ConfigError(f"campaign.vary.{self.name}.truncate", list(self.truncate), "an interval the normal reaches")


@dataclass
class CampaignSpec:
    name: str
    base: str
    base_raw: dict
    runs: int
    seed: int
    controllers: tuple[str, ...]
    recovered_rms: float
    sets: tuple[str, ...]
    vary: tuple[Vary, ...]
    text: str
    digest: str = field(default="")

    @property
    def python_controllers(self) -> tuple[str, ...]:
        """The controllers written in Python (``module:factory``): flown with ``simulate``, one run at a
        time, each chunk in a process of its own (``vtolftc.sim.callback``)."""
        return tuple(c for c in self.controllers if is_import_path(c))

    @property
    def grid_keys(self) -> tuple[Vary, ...]:
        return tuple(v for v in self.vary if v.kind in GRIDS)

    @functools.cached_property
    def grid_points(self) -> list[tuple]:
        return list(itertools.product(*(v.grid for v in self.grid_keys))) or [()]

    @property
    def total(self) -> int:
        return self.runs * len(self.grid_points)

    def params(self, i: int) -> dict[str, Any]:
        """Run i's varied values, from (seed, i) alone."""
        point = self.grid_points[i // self.runs]
        rng = np.random.default_rng([self.seed, i])
        out: dict[str, Any] = {}
        g = iter(point)
        for v in self.vary:
            out[v.name] = next(g) if v.kind in GRIDS else v.sample(rng)
        return out

    def scenario(self, i: int):
        """Run i's scenario (ConfigError if its sampled values are not allowed)."""
        return from_dict(apply_overrides(self._set_raw, self._lines(self.params(i))), name=self.name)

    @functools.cached_property
    def _set_raw(self) -> dict:
        """The base with the spec's ``set`` lines applied: what every run starts from."""
        return apply_overrides(self.base_raw, list(self.sets))

    def law_bounds(self) -> dict[str, float]:
        """The bounds of Assumption 1 the law is built for (run 0's), drawn on the maps."""
        c = self.scenario(0).controller
        return {"eps_bar": c.eps_bar, "eps_bar_tau": c.eps_bar_tau}

    def overrides(self, params: dict[str, Any]) -> list[str]:
        """``--set`` lines for these values on top of the base (a component sets its whole vector)."""
        return [*self.sets, *self._lines(params)]

    def _lines(self, params: dict[str, Any]) -> list[str]:
        """``--set`` lines for these values on top of the base and the spec's ``set`` lines."""
        raw = self._set_raw
        vectors: dict[str, list] = {}
        lines = []
        for v in self.vary:
            value = params[v.name]
            if v.key == ROTOR_INDEX:
                continue  # applied last, below
            sec, key = v.key.split(".", 1)
            current = raw.get(sec, {}).get(key, _default(v.key))
            if v.index is not None:
                vec = vectors.setdefault(v.key, list(current))
                vec[v.index] = value
            elif isinstance(current, (list, tuple)) and not isinstance(value, (list, tuple)):
                if not current:
                    raise ConfigError(f"campaign.vary.{v.name}", value, "a key whose value has components to set")
                vectors[v.key] = [value] * len(current)  # a whole vector: every component
            else:
                lines.append(f"{v.key}={toml_value(value)}")
        lines += [f"{k}={toml_value(vec)}" for k, vec in vectors.items()]
        if ROTOR_INDEX in params:  # rotor 1's faults, as written, move to the chosen rotor (acts last)
            lines.append(f"{ROTOR_INDEX}={int(params[ROTOR_INDEX])}")
        return lines


@functools.cache
def _default(key: str):
    from ..scenario.config import SECTIONS

    sec, name = key.split(".", 1)
    return getattr(SECTIONS[sec](), name)


def shipped() -> list[str]:
    return sorted(p.name[:-5] for p in (resources.files("vtolftc") / "campaigns").iterdir() if p.name.endswith(".toml"))


def spec_text(spec: str | Path) -> str:
    """A shipped campaign's TOML (or a spec file's), as written; ScenarioNotFound naming the shipped ones."""
    name = str(spec)
    if name in shipped():
        return (resources.files("vtolftc") / "campaigns" / f"{name}.toml").read_text()
    if Path(name).is_file():
        return Path(name).read_text(encoding="utf-8")
    from ..errors import ScenarioNotFound

    near = difflib.get_close_matches(name, shipped(), n=1)
    hint = f"; did you mean '{near[0]}'?" if near else ""
    raise ScenarioNotFound(f"'{name}': no shipped campaign and no file of that name (shipped: {', '.join(shipped())}){hint}")


def load_spec(spec: str | Path, overrides: list[str] | None = None) -> CampaignSpec:
    """A shipped campaign name or a TOML path, validated; ``overrides`` are ``--set`` lines for every run."""
    name = str(spec)
    if name in shipped():
        text = (resources.files("vtolftc") / "campaigns" / f"{name}.toml").read_text()
        folder = None
    elif Path(name).is_file():
        text = Path(name).read_text(encoding="utf-8")
        folder = Path(name).parent
    else:
        raise ScenarioNotFound(f"'{name}' is neither a shipped campaign ({', '.join(shipped())}) nor a TOML file")
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError("campaign spec", name, f"valid TOML ({exc})") from None
    base = raw.pop("base", None)
    if not isinstance(base, str):
        raise ConfigError("base", base, "the name of a preset or the path of a scenario file")
    camp = raw.pop("campaign", None)
    if not isinstance(camp, dict):
        raise ConfigError("campaign", camp, "a [campaign] table")
    from ..scenario.config import preset_names

    base_path = base if base in preset_names() or folder is None else str(folder / base)
    base_raw, _ = load_raw(base_path)
    base_raw = merge_raw(base_raw, raw)  # scenario tables in the spec itself change the base
    known = {"name", "runs", "seed", "controllers", "recovered_rms", "set", "vary"}
    for k in camp:
        if k not in known:
            raise ConfigError(f"campaign.{k}", camp[k], "one of " + ", ".join(sorted(known)))
    runs = camp.get("runs", 1)
    if isinstance(runs, bool) or not isinstance(runs, int) or runs <= 0:
        raise ConfigError("campaign.runs", runs, "a whole number of runs >= 1")
    seed = camp.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigError("campaign.seed", seed, "a whole number >= 0")
    ctrls = camp.get("controllers", ["rftc"])
    from ..control.registry import CONTROLLERS

    if not isinstance(ctrls, list) or not ctrls or any(
        not isinstance(c, str) or (c not in CONTROLLERS and not is_import_path(c)) for c in ctrls
    ):
        raise ConfigError(
            "campaign.controllers", ctrls, "a list of " + ", ".join(CONTROLLERS) + " or module:factory (a controller "
            "written in Python, docs/own-controller.md)"
        )
    if len(set(ctrls)) != len(ctrls):
        raise ConfigError("campaign.controllers", ctrls, "each controller once")
    thr = camp.get("recovered_rms")
    if thr is not None and (isinstance(thr, bool) or not isinstance(thr, (int, float)) or not thr > 0):
        raise ConfigError("campaign.recovered_rms", thr, "a positive number [m]")
    sets = camp.get("set", [])
    if not isinstance(sets, list) or any(not isinstance(s, str) for s in sets):
        raise ConfigError("campaign.set", sets, "a list of 'dotted.key=value' strings")
    sets = [*sets, *(overrides or [])]
    apply_overrides(base_raw, sets)  # each line checked
    if thr is not None:  # every run's own `recovered` verdict uses the campaign's threshold (in the base, not in
        base_raw = apply_overrides(base_raw, [f"metrics.recovered_rms={float(thr)!r}"])  # `sets`: the digest stays)
    vary = tuple(_vary(k, v) for k, v in (camp.get("vary") or {}).items())
    n = from_dict(apply_overrides(base_raw, sets)).vehicle.n_rotors
    for v in vary:  # a rotor the base vehicle has
        if v.key == ROTOR_INDEX and max(v.args) >= n:
            raise ConfigError(f"campaign.vary.{v.key}.{v.kind}", list(v.args),
                              f"rotor indices 0 to {n - 1} (the base vehicle has {n} rotors)")  # fmt: skip
    out = CampaignSpec(
        name=str(camp.get("name", Path(name).stem)),
        base=base,
        base_raw=base_raw,
        runs=runs,
        seed=seed,
        controllers=tuple(ctrls),
        recovered_rms=float(thr) if thr is not None else 0.0,
        sets=tuple(sets),
        vary=vary,
        text=text,
    )
    first = out.scenario(0)  # the first run is a valid scenario
    for c in out.python_controllers:  # importable here and made for run 0, or one line naming what is wrong
        load_controller(c, first)
    if thr is None:  # the base scenario's metrics.recovered_rms
        out.recovered_rms = first.metrics.recovered_rms
    doc = {"text": text, "sets": list(sets), "format": FORMAT}
    out.digest = hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()[:16]
    return out


def _vary(name: str, dist) -> Vary:
    where = f"campaign.vary.{name}"
    m = _INDEXED.match(name)
    key, index = (m.group(1), int(m.group(2))) if m else (name, None)
    if key not in all_keys() and key != ROTOR_INDEX:
        near = difflib.get_close_matches(key, [*all_keys(), ROTOR_INDEX], n=1, cutoff=0.6)
        hint = f"; did you mean '{near[0]}'?" if near else ""
        raise ConfigError(
            where, dist, f"a settable key (see `vtolftc keys`) or {ROTOR_INDEX}, optionally with [i] for a component{hint}"
        )
    if not isinstance(dist, dict):
        raise ConfigError(where, dist, "a table such as { uniform = [0, 1] }")
    kinds = [k for k in dist if k in RANDOM + GRIDS]
    extra = [k for k in dist if k not in RANDOM + GRIDS + ("truncate",)]
    if len(kinds) != 1 or extra:
        raise ConfigError(where, dist, "one of " + ", ".join(RANDOM + GRIDS) + " (normal may add truncate)")
    kind = kinds[0]
    args = dist[kind]
    if not isinstance(args, list) or not args:
        raise ConfigError(f"{where}.{kind}", args, "a non-empty list")
    numeric = all(isinstance(a, (int, float)) and not isinstance(a, bool) and math.isfinite(a) for a in args)
    if kind in ("uniform", "loguniform", "normal", "linspace") and not numeric:
        raise ConfigError(f"{where}.{kind}", args, "finite numbers")
    if kind in ("uniform", "loguniform", "normal") and len(args) != 2:
        raise ConfigError(f"{where}.{kind}", args, "two numbers")
    if kind in ("uniform", "loguniform") and not args[0] <= args[1]:
        raise ConfigError(f"{where}.{kind}", args, "[lo, hi] with lo <= hi")
    if kind == "integers" and not (
        len(args) == 2 and all(isinstance(a, int) and not isinstance(a, bool) for a in args) and args[0] <= args[1]
    ):
        raise ConfigError(f"{where}.{kind}", args, "[lo, hi], two whole numbers with lo <= hi")
    if kind == "loguniform" and not args[0] > 0:
        raise ConfigError(f"{where}.{kind}", args, "[lo, hi] with 0 < lo <= hi")
    if kind == "normal" and not args[1] >= 0:
        raise ConfigError(f"{where}.{kind}", args, "[mu, sigma] with sigma >= 0")
    if kind == "linspace":
        if len(args) != 3 or args[2] != int(args[2]) or int(args[2]) < 1 or not args[0] <= args[1]:
            raise ConfigError(f"{where}.{kind}", args, "[lo, hi, n] with lo <= hi and a whole n >= 1")
    trunc = dist.get("truncate")
    if trunc is not None:
        ok = isinstance(trunc, list) and len(trunc) == 2 and all(isinstance(a, (int, float)) for a in trunc)
        if kind != "normal" or not ok or not trunc[0] < trunc[1]:
            raise ConfigError(f"{where}.truncate", trunc, "[lo, hi] with lo < hi, for a normal")
        trunc = (float(trunc[0]), float(trunc[1]))
    if key == ROTOR_INDEX and (kind not in ("choice", "values") or any(a not in range(MAX_ROTORS) for a in args)):
        raise ConfigError(f"{where}.{kind}", args, f"a choice (or values) of rotor indices 0 to {MAX_ROTORS - 1}")
    if key == ROTOR_INDEX:
        return Vary(key, index, kind, tuple(int(a) for a in args), trunc)
    if kind in ("choice", "values"):  # every value must be one the key allows
        from ..scenario.config import check_value

        for j, a in enumerate(args):
            if index is not None and not (isinstance(a, (int, float)) and not isinstance(a, bool)):
                raise ConfigError(f"{where}.{kind}[{j}]", a, "a number (one component of a vector)")
            if index is None and not isinstance(_default(key), (list, tuple)) or isinstance(a, list):
                try:
                    check_value(key, a)
                except ConfigError as exc:
                    raise ConfigError(f"{where}.{kind}[{j}]", a, f"a value {key} allows ({exc})") from None
    return Vary(key, index, kind, tuple(args), trunc)


# ---- flying and storing ---------------------------------------------------------------------


def _rows(spec: CampaignSpec, ids: list[int], threads, stop, keep_series: int = 0, engine: str = "scalar"):
    """The rows of runs ``ids`` for every controller, and the results of the runs below ``keep_series``
    (their whole log); rows None if a stop request cut them short. ``engine``: the batch engine's."""
    from ..sim.batch import simulate_batch
    from ..sim.run import simulate

    pairs, meta, rows, python = [], [], [], []
    for i in ids:
        params = spec.params(i)
        row0 = {"run": i, "seed": spec.seed, **{f"param.{k}": _cell(v) for k, v in params.items()}}
        try:
            scn = spec.scenario(i)
        except ConfigError as exc:
            for c in spec.controllers:
                rows.append({**row0, "controller": c, "status": "invalid", "status_reason": str(exc)})
            continue
        for c in spec.controllers:
            if is_import_path(c):
                python.append((scn, c, row0))
            else:
                pairs.append((scn, c))
                meta.append(row0)
    kept = []
    for scn, c, row0 in python:  # a controller written in Python: one run at a time, its own object each
        if stop is not None and stop():
            return None, []
        r = simulate(scn, load_controller(c, scn), stop=stop)
        if r.status.label == "interrupted":
            return None, []
        rows.append(_row(row0, r, c))
        if row0["run"] < keep_series:
            kept.append((row0["run"], r))
    if pairs:
        keep = [j for j, m in enumerate(meta) if m["run"] < keep_series]
        flown = simulate_batch(pairs, keep_series=keep, threads=threads, stop=stop, engine=engine)
        for m, r in zip(meta, flown, strict=True):
            if r.status.label == "interrupted":
                return None, []
            rows.append(_row(m, r, r.controller))
        kept += [(meta[j]["run"], flown[j]) for j in keep]
    return sorted(rows, key=lambda r: (r["run"], spec.controllers.index(r["controller"]))), kept


def _row(head: dict, result, controller: str) -> dict:
    """One campaign row: the run's id and varied values, every metric (JSON-clean) but the scenario's
    name, and the controller under the spec's name for it (a Python controller's ``module:factory``)."""
    met = {k: v for k, v in result.metrics().items() if k != "scenario"}
    return {**head, **met, "controller": controller}


def chunk_table(rows: list[dict]):
    """The rows as one Arrow table with a column for every key any row has (None where a row has none): the
    controllers of a campaign report different metrics (ftc's fdi_*, a law's own), and Arrow's from_pylist
    takes its columns from the first row alone, which dropped every later controller's own metrics."""
    import pyarrow as pa

    keys = list(dict.fromkeys(k for r in rows for k in r))
    return pa.Table.from_pylist([{k: r.get(k) for k in keys} for r in rows])


def check_keep_series(keep_series) -> None:
    """ConfigError unless ``keep_series`` is a whole number of runs >= 0."""
    if isinstance(keep_series, bool) or not isinstance(keep_series, int) or keep_series < 0:
        raise ConfigError("--keep-series", keep_series, "a whole number of runs >= 0")


def check_engine(engine) -> None:
    """An engine ``simulate_batch`` has, else a ConfigError naming the field (before a folder is touched)."""
    from ..sim.batch import ENGINES

    if engine not in ENGINES:
        raise ConfigError("engine", engine, f"one of {', '.join(repr(e) for e in ENGINES)}")


def series_folder(out: str | Path, run: int, controller: str) -> Path:
    """Where ``--keep-series`` puts the whole series of (run, controller): a run folder."""
    return Path(out) / "series" / f"run-{run:06d}-{controller}"


def _cell(v):
    return json.dumps(v) if isinstance(v, (list, tuple)) else v


@dataclass
class CampaignOutcome:
    out: Path
    total_rows: int
    flown_chunks: int
    kept_chunks: int
    interrupted: bool
    wall_s: float
    notes: list[str]


CHUNK_RUNS = 64


def _chunk_path(out: Path, c: int) -> Path:
    return out / "chunks" / f"chunk-{c:06d}.parquet"


def _readable(path: Path, rows: int) -> str | None:
    """None if ``path`` is a whole chunk of ``rows`` rows, else why not."""
    import pyarrow.parquet as pq

    try:
        n = pq.read_metadata(path).num_rows
    except Exception as exc:  # noqa: BLE001 - any unreadable file is a corrupt chunk
        return f"unreadable ({type(exc).__name__})"
    return None if n == rows else f"{n} rows, {rows} expected"


def run_campaign(
    spec: CampaignSpec,
    out: str | Path,
    *,
    threads: int | None = None,
    chunk_runs: int = CHUNK_RUNS,
    stop: Callable[[], bool] | None = None,
    progress: Callable[[int, int, int, float], None] | None = None,
    client=None,
    keep_series: int = 0,
    engine: str = "scalar",
) -> CampaignOutcome:
    """Fly every run of ``spec`` not yet stored under ``out``; returns what was done.

    ``client``: a ``distributed.Client`` (``dask_client``) to fly the chunks on a Dask cluster,
    each chunk one batch-engine call on a worker (retried elsewhere if its worker dies); None:
    here, the batch engine over ``threads`` threads. The rows do not depend on which.

    ``keep_series``: the runs with an id below it keep their whole series (at ``sim.log_dt``),
    each (run, controller) as a run folder ``series_folder(out, run, controller)`` (metrics.json,
    scenario.toml, timeseries.npz and .parquet: what ``vtolftc report`` and ``vtolftc animate``
    read), written before its chunk is stored; the other runs keep only their row.

    ``engine``: ``"scalar"`` or ``"lanes"``, the same rows to the bit (either may resume the other).
    """
    import pyarrow.parquet as pq

    check_keep_series(keep_series)
    check_engine(engine)
    out = Path(out)
    manifest = out / "campaign.json"
    if out.exists() and not out.is_dir():
        raise OutputError(f"--out {out}: not a folder")
    if out.exists() and any(out.iterdir()) and not manifest.exists():
        held = held_outputs(out) or "files and no campaign"
        raise OutputError(f"--out {out}: a new folder or one of this campaign; it holds {held}: choose another --out")
    if manifest.exists():
        try:
            old = json.loads(manifest.read_text())
        except (OSError, ValueError) as exc:
            raise OutputError(f"--out {out}: campaign.json is unreadable ({exc})") from None
        if old.get("digest") != spec.digest:
            raise OutputError(
                f"--out {out} holds campaign '{old.get('name')}' (spec {old.get('digest')}), not this spec"
                f" ({spec.digest}); use another --out to run it"
            )
        chunk_runs = int(old["chunk_runs"])
    (out / "chunks").mkdir(parents=True, exist_ok=True)
    try:
        lock_fd = acquire_lock(out)  # held for the whole campaign
    except BlockingIOError:
        raise OutputError(f"--out {out}: another vtolftc is writing this campaign") from None
    except OSError as exc:
        raise OutputError(f"--out {out}: a writable folder ({exc.strerror or exc})") from None
    try:
        if not manifest.exists():
            doc = {"name": spec.name, "digest": spec.digest, "base": spec.base, "runs": spec.total,
                   "controllers": list(spec.controllers), "chunk_runs": chunk_runs, "format": FORMAT,
                   "recovered_rms": spec.recovered_rms, "spec": spec.text, "sets": list(spec.sets),
                   "grid": [v.name for v in spec.grid_keys], "law_bounds": spec.law_bounds(),
                   "sizing": spec.scenario(0).controller.sizing}  # fmt: skip
            write_text(manifest, json.dumps(doc, indent=2) + "\n")
        for pattern in (f"{TMP_PREFIX}*", "*.tmp"):  # a chunk a kill left half written (now, and before)
            for tmp in (out / "chunks").glob(pattern):
                tmp.unlink()
        n_chunks = math.ceil(spec.total / chunk_runs)
        notes, todo, kept = [], [], 0
        for c in range(n_chunks):
            ids = list(range(c * chunk_runs, min((c + 1) * chunk_runs, spec.total)))
            path = _chunk_path(out, c)
            if path.exists():
                why = _readable(path, len(ids) * len(spec.controllers))
                if why is None:
                    kept += 1
                    continue
                notes.append(f"{path.name} was corrupt ({why}): flown again")
                path.unlink()
            todo.append((c, ids))
        t0 = time.perf_counter()
        done_runs = kept * chunk_runs
        flown = 0
        interrupted = False
        for c, ids, rows, whole in _flown(spec, todo, threads, stop, client, keep_series, engine):
            if rows is None:
                interrupted = True
                break
            for run, res in whole:  # before the chunk: a stored chunk always has its series
                res.save(series_folder(out, run, res.controller), ("parquet",))
            table = chunk_table(rows)
            path = _chunk_path(out, c)
            with atomic_path(path) as tmp:
                pq.write_table(table, tmp)
            flown += 1
            done_runs += len(ids)
            if progress is not None:
                progress(min(done_runs, spec.total), spec.total, _failures(rows), time.perf_counter() - t0)
        return CampaignOutcome(out, spec.total * len(spec.controllers), flown, kept, interrupted,
                               time.perf_counter() - t0, notes)  # fmt: skip
    finally:
        os.close(lock_fd)  # releases the lock


def _flown(spec: CampaignSpec, todo: list, threads, stop, client, keep_series: int, engine: str):
    """(chunk, run ids, rows, kept results) of each chunk as it is flown; rows None when a stop request ends it.

    Here, with a controller written in Python among the spec's, the chunks are flown in parallel
    processes (``threads`` of them, default every core), each chunk's Python runs one after another:
    the batch engine's threads cannot run Python in parallel."""
    if client is None and spec.python_controllers:
        yield from _in_processes(spec, todo, threads, stop, keep_series, engine)
        return
    if client is None:
        for c, ids in todo:
            if stop is not None and stop():
                yield c, ids, None, []
                return
            yield c, ids, *_rows(spec, ids, threads, stop, keep_series, engine)
        return
    from distributed import as_completed

    futures = {
        client.submit(_rows, spec, ids, 1, None, keep_series, engine, pure=False, retries=3): (c, ids)
        for c, ids in todo
    }
    try:
        for fut in as_completed(futures):
            if stop is not None and stop():
                yield *futures[fut], None, []
                return
            yield *futures[fut], *fut.result()
    finally:
        client.cancel(list(futures))


def _in_processes(spec: CampaignSpec, todo: list, threads, stop, keep_series: int, engine: str):
    import multiprocessing
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    workers = max(1, int(threads or os.cpu_count() or 1))
    # spawn, not fork: a process whose batch engine already ran numba's OpenMP threads must not fork
    # (GNU OpenMP aborts the child); each worker imports vtolftc and loads the compiled code from disk
    with ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn")) as pool:
        pending = {pool.submit(_rows, spec, ids, 1, None, keep_series, engine): (c, ids) for c, ids in todo}
        try:
            while pending:
                done, _ = wait(pending, timeout=0.2, return_when=FIRST_COMPLETED)
                if stop is not None and stop():
                    c, ids = next(iter(pending.values()))
                    yield c, ids, None, []
                    return
                for fut in done:
                    c, ids = pending.pop(fut)
                    yield c, ids, *fut.result()
        finally:
            for fut in pending:
                fut.cancel()


def dask_client(scheduler: str | None = None, workers: int | None = None):
    """A ``distributed.Client``: to the running scheduler at ``scheduler`` (e.g. tcp://host:8786), or to a
    ``LocalCluster`` of ``workers`` one-thread worker processes. Needs the ``dask`` extra."""
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise ConfigError(
            "--workers/--scheduler", scheduler or workers, "the dask extra installed: pip install -e '.[dask]'"
        ) from None
    if scheduler is not None:
        try:
            return Client(scheduler, timeout="5s")
        except (OSError, TimeoutError) as exc:
            raise ConfigError("--scheduler", scheduler, f"the address of a running Dask scheduler ({exc})") from None
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None)
    return Client(cluster)


def _failures(rows: list[dict]) -> int:
    return sum(1 for r in rows if r.get("status") != "completed")


def read_rows(out: str | Path):
    """Every stored row of the campaign under ``out`` as one pyarrow Table (chunks in order)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    out = Path(out)
    if not (out / "campaign.json").is_file():
        raise OutputError(f"{out}: not a campaign folder (no campaign.json)")
    paths = sorted((out / "chunks").glob("chunk-*.parquet"))
    if not paths:
        raise OutputError(f"{out}: no finished chunk yet")
    tables = [pq.read_table(p) for p in paths]
    return pa.concat_tables(tables, promote_options="permissive")
