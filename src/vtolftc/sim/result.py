"""One result object for a run: time series, running statistics, exit status, metrics.

Metrics, plots, export, the report and the CLI all read ``SimulationResult``. Errors are
``p - p_r`` and ``psi - psi_r`` (wrapped). Thrust and torque metrics are of what the
controller demands (T_n, tau_n); what the body receives after the faults (T_bar, tau_bar)
is in the time series.
"""

from __future__ import annotations

import csv
import enum
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..base import records as L
from ..base.outputs import atomic_path, write_text
from ..base.windows import TAIL_S, window_too_short
from ..errors import ConfigError
from ..model.dynamics import stage_time
from .metric_defs import LAW_METRICS, about


class ExitStatus(enum.IntEnum):
    """Why a run ended."""

    COMPLETED = L.EXIT_COMPLETED
    NONFINITE_STATE = L.EXIT_NONFINITE
    OMEGA_LIMIT = L.EXIT_OMEGA_LIMIT
    POSITION_ERROR_LIMIT = L.EXIT_POSITION_LIMIT
    PITCH_SINGULARITY = L.EXIT_PITCH_SINGULAR
    UCZ_NONPOSITIVE = L.EXIT_UCZ_NONPOSITIVE
    BARRIER_LEFT = L.EXIT_BARRIER_LEFT
    INTERRUPTED = L.EXIT_INTERRUPTED
    CONTROLLER_ERROR = L.EXIT_CONTROLLER_ERROR

    @property
    def label(self) -> str:
        return self.name.lower()

    def __str__(self) -> str:  # print(result.status) says "completed", not 0
        return self.label

    def __format__(self, spec: str) -> str:
        return format(self.label, spec)

    @property
    def ok(self) -> bool:
        """True only for a run that reached sim.t_final."""
        return self is ExitStatus.COMPLETED

    @property
    def reason(self) -> str:
        return _REASONS[self]


_REASONS = {
    ExitStatus.COMPLETED: "reached sim.t_final",
    ExitStatus.NONFINITE_STATE: "the state or the control became NaN or infinite",
    ExitStatus.OMEGA_LIMIT: "|omega| exceeded sim.max_omega",
    ExitStatus.POSITION_ERROR_LIMIT: "|p - p_r| exceeded sim.max_pos_err",
    ExitStatus.PITCH_SINGULARITY: "|theta| reached pi/2 - sim.pitch_margin (Euler singularity)",
    ExitStatus.UCZ_NONPOSITIVE: "u_c,z <= 0: the attitude extraction (21) is meaningless",
    ExitStatus.BARRIER_LEFT: "|theta_e| >= k_theta: the barrier of the manifold (26) was left",
    ExitStatus.INTERRUPTED: "stopped from outside (Ctrl-C, SIGTERM or a stop request) before sim.t_final",
    ExitStatus.CONTROLLER_ERROR: "the controller's own Python code failed: it raised, or returned a command "
    "that is not allowed (the metric controller_error says how)",
}

# name -> (first log column, width, unit / meaning), from the log record's declaration
# (``base.records.log_series``); a per-rotor series (PER_ROTOR) is MAX_ROTORS wide in the log, of
# which a run serves and exports the vehicle's n
_FIELDS = L.log_series()
SERIES = {name: (fl.offset, fl.width, fl.unit) for name, fl in _FIELDS.items()}
PER_ROTOR = tuple(name for name, fl in _FIELDS.items() if fl.per_rotor)


def _wrap(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def _clean(v):
    """JSON-ready: floats stay floats, non-finite floats become None (inside lists and dicts too)."""
    if isinstance(v, dict):
        return {k: _clean(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_clean(x) for x in v]
    if isinstance(v, (bool, str, int)) or v is None:
        return v
    v = float(v)
    return v if math.isfinite(v) else None


@dataclass(frozen=True)
class SimulationResult:
    """Everything a run produced.

    Attributes:
        scenario: the Scenario as flown (controller section as the controller used it).
        controller: the controller's name.
        status: why the run ended.
        log: (n_rows, N_LOG) time series, one row per ``sim.log_dt`` and one at the end;
            read columns by name with ``result["p"]`` etc. (see ``SERIES``).
        stats: running statistics over every control step (``records.STAT_*``).
        t_end: time of the last state [s].
        steps: integration steps taken.
        wall_time_s: wall-clock time of the compiled loop [s], without ``compile_time_s``.
        rotor_stage: whether the wrench went through the mixer (rotor faults present).
        compile_time_s: time of the loop's first call (one step): loading it from the cache, or
            compiling it (about a minute) when the cache is cold; near 0 later in the same process.
        controller_error: with status CONTROLLER_ERROR, what the Python controller did wrong (one
            line); ``controller_traceback`` its traceback, when it raised.
    """

    scenario: Any
    controller: str
    status: ExitStatus
    log: np.ndarray
    stats: np.ndarray
    t_end: float
    steps: int
    wall_time_s: float
    rotor_stage: bool
    compile_time_s: float = 0.0
    controller_error: str | None = None
    controller_traceback: str | None = None

    @classmethod
    def from_loop(
        cls,
        scenario,
        controller: str,
        code: int,
        log,
        stats,
        lp,
        stage_kind: int,
        wall_time_s: float,
        compile_time_s: float,
        controller_error: str | None = None,
        controller_traceback: str | None = None,
    ) -> SimulationResult:
        """The record of a run the loop ended with exit ``code``, loop state ``lp`` (its last step),
        ``log`` rows oldest first and statistics ``stats``."""
        steps = int(lp[L.LOOP_K])
        return cls(
            scenario=scenario,
            controller=controller,
            status=ExitStatus(int(code)),
            log=log,
            stats=stats,
            t_end=float(stage_time(steps, scenario.sim.dt, 0)),
            steps=steps,
            wall_time_s=wall_time_s,
            rotor_stage=stage_kind != L.ROTOR_STAGE_NONE,
            compile_time_s=compile_time_s,
            controller_error=controller_error,
            controller_traceback=controller_traceback,
        )

    @classmethod
    def load(cls, run_dir: str | Path) -> SimulationResult:
        """The run a folder holds (``save``'s scenario.toml, timeseries.npz and metrics.json: a run of
        ``vtolftc run``, a compare's or a campaign's kept series, one saved by the API), with its
        log and statistics as they were; OutputError naming what is missing."""
        from ..errors import OutputError
        from ..scenario.config import load_scenario

        d = Path(run_dir)
        need = [d / "scenario.toml", d / "timeseries.npz", d / "metrics.json"]
        missing = [p.name for p in need if not p.is_file()]
        if not d.is_dir() or missing:
            raise OutputError(f"'{d}': not a run folder (it has no {', '.join(missing) or 'files'}; a run folder holds "
                              "the scenario.toml, timeseries.npz and metrics.json that `vtolftc run` writes)")  # fmt: skip
        try:
            m = json.loads((d / "metrics.json").read_text(encoding="utf-8"))
            with np.load(d / "timeseries.npz") as z:
                series = {name: np.asarray(z[name]) for name in SERIES if name in z.files}
                stats = np.asarray(z["stats"], dtype=np.float64)
        except (OSError, ValueError, KeyError) as exc:
            raise OutputError(f"'{d}': its metrics.json or timeseries.npz is not readable ({exc})") from None
        n = len(series["t"])
        log = np.zeros((n, L.N_LOG))
        for name, v in series.items():
            col, width, _ = SERIES[name]
            v = v.reshape(n, -1)[:, :width]  # a per-rotor series holds the vehicle's n <= width
            log[:, col : col + v.shape[1]] = v
        full = np.asarray(L.stats_of_older(stats))  # a folder of an older version: in today's layout
        status = next((st for st in ExitStatus if st.label == m.get("status")), ExitStatus.COMPLETED)
        return cls(
            scenario=load_scenario(d / "scenario.toml"),
            controller=str(m.get("controller")),
            status=status,
            log=log,
            stats=full,
            t_end=float(m.get("t_end", series["t"][-1])),
            steps=int(m.get("steps") or 0),
            wall_time_s=float(m.get("wall_time_s") or 0.0),
            rotor_stage="rotor_cmd_min" in m,
            compile_time_s=float(m.get("compile_time_s") or 0.0),
            controller_error=m.get("controller_error"),
        )

    def __getitem__(self, name: str) -> np.ndarray:
        """The named series (``SERIES``), or one of the flown law's own names of a shared series
        (``Law.outputs``: under ``se3``, ``"e_R"`` is the series ``"s_a"`` holds)."""
        if name not in SERIES:
            from ..control.registry import CONTROLLERS, law

            own = law(self.controller).outputs if self.controller in CONTROLLERS else {}
            if name not in own:
                raise KeyError(
                    f"{name!r}: not a series of this run; series: {', '.join(SERIES)}; "
                    f"{self.controller}'s own names: {', '.join(own) or 'none'}"
                )
            name = own[name]
        col, width, _ = SERIES[name]
        if name in PER_ROTOR:
            width = self.n_rotors
        return self.log[:, col] if width == 1 else self.log[:, col : col + width]

    @property
    def n_rotors(self) -> int:
        """How many rotors the vehicle has: the width of the per-rotor series and metrics."""
        return self.scenario.vehicle.n_rotors

    @property
    def time(self) -> np.ndarray:
        return self["t"]

    @property
    def pos_err(self) -> np.ndarray:
        """p - p_r at each log row, (n, 3)."""
        return self["p"] - self["p_r"]

    @property
    def yaw_err(self) -> np.ndarray:
        return _wrap(self["gamma"][:, 2] - self["psi_r"])

    @property
    def vel_err(self) -> np.ndarray:
        return self["v"] - self["v_r"]

    def metrics(self) -> dict[str, Any]:
        """The run's figures of merit (SI units); None where a window is empty.

        A run that diverged may hold huge values: a metric that overflows is None, as every
        non-finite one, with no NumPy warning; the run's ``status`` says what happened."""
        with np.errstate(all="ignore"):
            return self._metrics()

    def _metrics(self) -> dict[str, Any]:
        s = self.stats
        sim = self.scenario.sim
        onset = self.scenario.faults.first_onset()
        e_final = self.pos_err[-1]
        settle = self.scenario.metrics.settle_time
        n_win = s[L.STAT_SQ_ERR_N]
        # one sample is not an RMS: a window under MIN_WINDOW_S or MIN_WINDOW_SAMPLES steps gives None
        short = window_too_short(self.t_end - (onset + settle), n_win)
        rms = math.sqrt(s[L.STAT_SQ_ERR_SUM] / n_win) if not short else float("nan")
        # recovered: completed and settled; unknown (None) for a completed run without a window
        recovered = False if not self.status.ok else None if short else bool(rms < self.scenario.metrics.recovered_rms)
        peak = s[L.STAT_PEAK_AFTER_FAULT] if self.t_end >= onset else float("nan")
        drop = s[L.STAT_DROP_AFTER_FAULT] if self.t_end >= onset else float("nan")
        # reversals per second over the last TAIL_S of the run, from the cumulative counter
        t = self.time
        rev = self["torque_reversals"]
        t0 = max(0.0, self.t_end - TAIL_S)
        k0 = int(np.searchsorted(t, t0 - 1e-9))
        span = self.t_end - t[k0]
        rate = (rev[-1] - rev[k0]) / span if span > 0 else np.full(3, np.nan)
        ucz_bad = int(s[L.STAT_UCZ_BAD_STEPS])
        out = {
            "scenario": self.scenario.name,
            "controller": self.controller,
            "status": self.status.label,
            "status_reason": self.status.reason,
            "recovered": recovered,
            "t_end": self.t_end,
            "t_final": sim.t_final,
            "dt": sim.dt,
            "control_dt": sim.control_dt,
            "settle_time": settle,
            "recovered_rms": self.scenario.metrics.recovered_rms,
            "steps": self.steps,
            "wall_time_s": self.wall_time_s,
            "compile_time_s": self.compile_time_s,
            "steps_per_s": self.steps / self.wall_time_s if self.wall_time_s > 0 else None,
            "pos_err_final": float(np.linalg.norm(e_final)),
            "pos_err_final_xyz": e_final.tolist(),
            "yaw_err_final": float(abs(self.yaw_err[-1])),
            "pos_err_rms_settled": rms,
            "pos_err_peak_after_fault": peak,
            "alt_drop_max_after_fault": drop,
            "thrust_max": s[L.STAT_THRUST_MAX],
            "thrust_max_over_weight": s[L.STAT_THRUST_MAX]
            / (self.scenario.vehicle.mass * self.scenario.vehicle.gravity),
            "torque_max_abs": s[L.STAT_TORQUE_MAX : L.STAT_TORQUE_MAX + 3].tolist(),
            "torque_max_abs_after_1s": s[L.STAT_TORQUE_MAX_AFTER_1S : L.STAT_TORQUE_MAX_AFTER_1S + 3].tolist(),
            "torque_reversals_per_s": np.asarray(rate).tolist(),
            "u_cz_min": s[L.STAT_UCZ_MIN],
            "u_cz_nonpositive_steps": ucz_bad,
            "u_cz_nonpositive_first_t": s[L.STAT_UCZ_BAD_FIRST_T] if ucz_bad else None,
            "barrier_left_steps": int(s[L.STAT_BARRIER_STEPS]),
            "barrier_left_first_t": s[L.STAT_BARRIER_FIRST_T] if s[L.STAT_BARRIER_STEPS] else None,
            "theta_abs_max": s[L.STAT_THETA_ABS_MAX],
            "fault_onset": onset,
            "force_limit_fraction": s[L.STAT_FORCE_LIMIT_STEPS] / max(s[L.STAT_CTRL_STEPS], 1.0),
            "torque_increment_rms_after_1s": (
                np.sqrt(s[L.STAT_DTAU_SQ : L.STAT_DTAU_SQ + 3] / s[L.STAT_CTRL_STEPS_AFTER_1S]).tolist()
                if s[L.STAT_CTRL_STEPS_AFTER_1S] > 0
                else None
            ),
        }
        out.update(self._rotor_metrics())
        if not self.scenario.faults.acts():
            out["fault_onset"] = None  # no fault acts (a sampled size of zero): no onset to report
        for k in self.undefined_metrics():
            out[k] = None
        if self.controller_error is not None:  # only then: the rows of every other run keep their keys
            out["controller_error"] = self.controller_error
        return {k: _clean(v) for k, v in out.items()}

    def undefined_metrics(self) -> tuple[str, ...]:
        """The law-internal metrics (``base.records.LAW_METRICS``) the law that flew does not define
        (``Law.metrics``): None in ``metrics()``. A Python controller defines none of them."""
        from ..control.registry import CONTROLLERS, law

        name = self.scenario.controller.name
        defined = law(name).metrics if name in CONTROLLERS else ()
        return tuple(k for k in LAW_METRICS if k not in defined)

    def metrics_about(self, names=None) -> dict[str, dict]:
        """Unit, window (and its bounds in this run [s]) and meaning of each metric (``sim.metric_defs``)."""
        return about(
            names if names is not None else self.metrics(),
            self.t_end,
            self.scenario.faults.first_onset(),
            self.scenario.metrics.settle_time,
            self.undefined_metrics(),
        )

    def metrics_document(self) -> dict[str, Any]:
        """metrics.json: the metrics, then ``about``: each one's unit and window (``metrics_about``)."""
        m = self.metrics()
        return {**m, "about": _clean(self.metrics_about(m))}

    def _rotor_metrics(self) -> dict[str, Any]:
        """Rotor figures: commands, thrusts, saturation and what could not be allocated."""
        s = self.stats
        scn = self.scenario
        limited = scn.actuators.model == "rotors"
        out: dict[str, Any] = {"actuators": scn.actuators.model}
        if not self.rotor_stage:
            return out
        n = self.n_rotors
        vec = lambda k: s[k : k + n].tolist()  # noqa: E731 - one per rotor
        wrench = lambda k: s[k : k + 4].tolist()  # noqa: E731 - [T, tau_x, tau_y, tau_z]
        out.update(
            {
                "rotor_cmd_min": vec(L.STAT_FCMD_MIN),
                "rotor_cmd_max": vec(L.STAT_FCMD_MAX),
                "rotor_cmd_max_after_fault": vec(L.STAT_FCMD_MAX_AFTER_FAULT),
                "rotor_cmd_min_after_fault": vec(L.STAT_FCMD_MIN_AFTER_FAULT),
                "rotor_thrust_min": vec(L.STAT_ROTOR_MIN),
                "rotor_thrust_max": vec(L.STAT_ROTOR_MAX),
            }
        )
        if limited:
            f_max = scn.actuators.f_max(scn.vehicle)
            after = s[L.STAT_FCMD_MAX_AFTER_FAULT : L.STAT_FCMD_MAX_AFTER_FAULT + n]
            out.update(
                {
                    "rotor_f_min": scn.actuators.f_min,
                    "rotor_f_max": f_max,
                    "rotor_saturation_fraction": s[L.STAT_SAT_STEPS] / max(s[L.STAT_CTRL_STEPS], 1.0),
                    "rotor_saturation_fraction_after_1s": (
                        s[L.STAT_SAT_STEPS_AFTER_1S] / s[L.STAT_CTRL_STEPS_AFTER_1S]
                        if s[L.STAT_CTRL_STEPS_AFTER_1S] > 0
                        else None
                    ),
                    "rotor_utilisation_max": float(np.max(s[L.STAT_FCMD_MAX : L.STAT_FCMD_MAX + n])) / f_max,
                    "rotor_utilisation_max_after_fault": float(np.max(after)) / f_max,
                    "unallocated_max_abs": wrench(L.STAT_UNALLOC_MAX),
                    "unallocated_max_abs_after_fault": (
                        wrench(L.STAT_UNALLOC_MAX_AFTER_FAULT) if self.t_end >= scn.faults.first_onset() else None
                    ),
                }
            )
            f = scn.faults
            oracle = scn.isolates()
            if scn.isolates_at_detection():
                out["rotor_isolation"] = "detection"
                out["rotors_isolated"] = self._fdi_rotors()
            else:
                out["rotor_isolation"] = "oracle" if oracle else "never"
                out["rotors_isolated"] = [
                    j + 1 for j, (mode, t) in enumerate(zip(f.rotor_mode, f.rotor_onsets(), strict=True))
                    if oracle and mode != "ok" and t <= self.t_end
                ]  # fmt: skip
            if scn.fdi_on():
                out.update(self._fdi_metrics())
        return out

    def _fdi_rotors(self) -> list[int]:
        """The rotors the detector named (1-based), from its mask."""
        mask = int(self.stats[L.STAT_FDI_MASK])
        return [j + 1 for j in range(self.n_rotors) if mask >> j & 1]

    def _fdi_metrics(self) -> dict[str, Any]:
        """What the detector of [fdi] found: when, which rotor, how late after the first complete loss."""
        s = self.stats
        f = self.scenario.faults
        lost = [(t, j + 1) for j, (mode, t) in enumerate(zip(f.rotor_mode, f.rotor_onsets(), strict=True))
                if mode == "lost" and t <= self.t_end]  # fmt: skip
        first_t = s[L.STAT_FDI_FIRST_T] if s[L.STAT_FDI_N] > 0 else None
        onset = min(lost)[0] if lost else None
        named = self._fdi_rotors()
        return {
            "fdi_detected_t": first_t,
            "fdi_rotor": int(s[L.STAT_FDI_FIRST_ROTOR]) + 1 if first_t is not None else None,
            "fdi_rotors": named,
            "fdi_delay_s": first_t - onset if first_t is not None and onset is not None else None,
            "fdi_false_alarm": bool(
                any(r not in {j for _, j in lost} for r in named) or (first_t is not None and (onset is None or first_t < onset))
            ),
            "fdi_peak_share": s[L.STAT_FDI_PEAK],
        }

    # ---- export ----------------------------------------------------------------------------

    def columns(self) -> list[tuple[str, np.ndarray]]:
        """Flat (name, column) pairs, e.g. ('p_x', ...), for CSV and tables."""
        cols = []
        for name, (col, width, _) in SERIES.items():
            if width == 1:
                cols.append((name, self.log[:, col]))
                continue
            if name in PER_ROTOR:  # rotor_cmd_1 ... rotor_cmd_n
                labels = [str(j + 1) for j in range(self.n_rotors)]
            else:
                labels = {"q": "wxyz", "unallocated": ("T", "x", "y", "z")}.get(name, "xyz")
            for i, lab in enumerate(labels):
                cols.append((f"{name}_{lab}", self.log[:, col + i]))
        return cols

    def save(self, out_dir: str | Path, formats: tuple[str, ...] = ("csv",)) -> dict[str, Path]:
        """Write scenario.toml, timeseries.npz, the time series in each of ``formats`` and, last,
        metrics.json into ``out_dir``.

        ``formats``: "csv" (timeseries.csv), "mat" (timeseries.mat: MATLAB, one variable per CSV
        column with the same name, and a struct ``units``), "parquet" (timeseries.parquet). Each
        file is written to a temporary name and renamed into place (``vtolftc.base.outputs``), so a
        ``metrics.json`` always stands beside complete data. The CSV is written in chunks of rows:
        its memory does not grow with the log. scenario.toml is the scenario as flown (sized values
        included): ``vtolftc run scenario.toml`` flies it again.
        """
        from ..scenario.config import to_toml

        bad = [f for f in formats if f not in EXPORT_FORMATS]
        if bad:
            raise ConfigError("--format", bad[0], "one of " + ", ".join(EXPORT_FORMATS))
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        paths = {"scenario": out / "scenario.toml", "npz": out / "timeseries.npz"}
        write_text(paths["scenario"], to_toml(self.scenario))
        with atomic_path(paths["npz"]) as tmp:
            with tmp.open("wb") as fh:
                np.savez_compressed(fh, **{name: self[name] for name in SERIES}, stats=self.stats)
        cols = self.columns()
        if "csv" in formats:
            paths["csv"] = out / "timeseries.csv"
            with atomic_path(paths["csv"]) as tmp:
                with tmp.open("w", newline="") as fh:
                    w = csv.writer(fh)
                    w.writerow([c[0] for c in cols])
                    for k in range(0, self.log.shape[0], CSV_CHUNK_ROWS):
                        w.writerows(np.column_stack([c[1][k : k + CSV_CHUNK_ROWS] for c in cols]).tolist())
        if "mat" in formats:
            from scipy.io import savemat

            paths["mat"] = out / "timeseries.mat"
            units = {name: self._column_unit(name) for name, _ in cols}
            with atomic_path(paths["mat"]) as tmp:
                with tmp.open("wb") as fh:
                    savemat(fh, {**{n: c for n, c in cols}, "units": units}, do_compression=True)
        if "parquet" in formats:
            import pyarrow as pa
            import pyarrow.parquet as pq

            paths["parquet"] = out / "timeseries.parquet"
            table = pa.table({n: c for n, c in cols})
            table = table.replace_schema_metadata({"units": json.dumps({n: self._column_unit(n) for n, _ in cols})})
            with atomic_path(paths["parquet"]) as tmp:
                pq.write_table(table, tmp)
        if self.controller_traceback:  # the Python controller's own traceback, beside its data
            write_text(out / "controller_error.txt", self.controller_traceback)
            paths["controller_error"] = out / "controller_error.txt"
        paths["metrics"] = out / "metrics.json"
        write_text(paths["metrics"], json.dumps(self.metrics_document(), indent=2) + "\n")
        return paths

    @staticmethod
    def _column_unit(column: str) -> str:
        """The unit of a flat column (``p_x`` -> the unit of ``p``)."""
        if column in SERIES:
            return SERIES[column][2]
        return SERIES[column.rsplit("_", 1)[0]][2]


CSV_CHUNK_ROWS = 10_000
EXPORT_FORMATS = ("csv", "mat", "parquet")
