"""``vtolftc fdi RUN_DIR``: the rotor-loss detector of ``[fdi]`` replayed over a saved run's log.

The detector (``vtolftc.model.fdi``) reads, at each control step, the body rates and the rotor commands just
allocated. A run folder logs both (``omega``, ``rotor_cmd``); when it logged every control step
(``sim.log_dt = sim.control_dt``) the replay steps the very compiled ``fdi_step`` the loop steps (``sim.stepping.Detector``), row by row,
and says which rotors it names, when, and how close the others came (the largest missing share a
well-fitting single rotor showed before the first detection). ``--set fdi.KEY=VALUE`` replays it with
other settings (a threshold, a filter): what a flight-log user asks of a detector before trusting it.

What the log holds is the plant's state: with ``sensors.model = "noisy"`` the detector saw, in flight, the
noisy and delayed measurement, so the replay can differ from the run's own ``fdi_*`` metrics; with exact
sensors it is the same detection, to the control step (tested).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..base import records as L
from ..errors import ConfigError


@dataclass(frozen=True)
class Replay:
    """What the replayed detector found: ``detections`` (rotor, 1-based; time [s]) in order of time,
    ``peak_share`` the largest missing share shown before the first, ``threshold`` ``fdi.loss_threshold``,
    ``first_loss`` the first onset of a rotor the scenario loses completely (None: none), ``exact`` whether the
    log is what the detector saw in flight (exact sensors)."""

    run_dir: str
    detections: list[tuple[int, float]]
    peak_share: float
    threshold: float
    first_loss: float | None
    exact: bool
    steps: int

    def as_dict(self) -> dict:
        return {
            "run_dir": self.run_dir,
            "detections": [{"rotor": j, "t": t} for j, t in self.detections],
            "peak_share": self.peak_share,
            "loss_threshold": self.threshold,
            "first_loss_onset": self.first_loss,
            "delay_s": self.detections[0][1] - self.first_loss if self.detections and self.first_loss is not None
            else None,
            "log_is_what_it_saw": self.exact,
            "control_steps": self.steps,
        }  # fmt: skip

    def lines(self) -> list[str]:
        out = []
        if not self.detections:
            out.append(f"no rotor detected over {self.steps} control steps; the largest missing share shown "
                       f"{self.peak_share:.3g} "
                       f"(fdi.loss_threshold = {self.threshold:g})")  # fmt: skip
        for j, t in self.detections:
            late = f", {t - self.first_loss:.3f} s after the first complete loss" if self.first_loss is not None else (
                ": the scenario loses no rotor completely (a false alarm)")  # fmt: skip
            out.append(f"rotor {j} detected at t = {t:.3f} s{late}")
        if not self.exact:
            out.append("note: the log holds the plant's state; in flight the detector saw the noisy, delayed "
                       "measurement (sensors.model = 'noisy'), so this replay can differ from the run's fdi_* metrics")  # fmt: skip
        return out


def _with_fdi(scn, overrides: list[str]):
    """The run's scenario with the detector on and the ``fdi.*`` overrides (any other key: a ConfigError)."""
    from ..scenario.config import apply_overrides, from_dict

    for item in overrides:
        if not item.split("=", 1)[0].strip().startswith("fdi."):
            raise ConfigError("--set", item, "an [fdi] key (fdi.loss_threshold=0.9, ...): the replay changes only the "
                              "detector, the flight is the log's")  # fmt: skip
    return from_dict(apply_overrides(scn.to_dict(), [*overrides, "fdi.model=on"]), scn.name)


def replay(run_dir: str | Path, overrides: list[str] | None = None) -> Replay:
    """The detector of ``[fdi]`` over the run folder's logged rates and rotor commands (module doc)."""
    from ..sim.packing import pack_model, pack_vehicle
    from ..sim.result import SimulationResult
    from ..sim.stepping import Detector

    res = SimulationResult.load(run_dir)
    scn = _with_fdi(res.scenario, list(overrides or []))
    if scn.actuators.model != "rotors":
        raise ConfigError("RUN_DIR", str(run_dir), "a run with actuators.model = 'rotors' (the detector reads the rotor "
                          "commands)")  # fmt: skip
    h = scn.sim.control_dt
    if not math.isclose(scn.sim.log_dt, h, rel_tol=1e-9):
        raise ConfigError("RUN_DIR", str(run_dir), f"a run logged at every control step (its sim.log_dt = "
                          f"{scn.sim.log_dt:g} s, sim.control_dt = {h:g} s: fly it again with --set sim.log_dt={h:g})")  # fmt: skip
    det = Detector(scn, pack_model(pack_vehicle(scn.vehicle, scn.actuators, scn.isolates()), scn.model_vehicle()))
    n = scn.vehicle.n_rotors
    t = res.time
    ks = np.rint(t / h)
    rows = np.flatnonzero(np.isclose(t, ks * h, rtol=0.0, atol=1e-9 * max(h, 1.0)))
    rows = rows[np.concatenate([[True], np.diff(ks[rows]) > 0])] if rows.size else rows  # control instants, once
    states = np.column_stack([res["p"], res["v"], res["q"], res["omega"]])
    cmd = np.zeros((len(t), L.MAX_ROTORS))
    cmd[:, :n] = res["rotor_cmd"]
    for k in rows:
        det.step(states[k], float(t[k]), cmd[k])
    lost = [o for mode, o in zip(scn.faults.rotor_mode, scn.faults.rotor_onsets(), strict=True) if mode == "lost"]
    return Replay(str(run_dir), det.detected, det.peak_share, scn.fdi.loss_threshold,
                  min(lost) if lost else None, scn.sensors.model != "noisy", det.steps)  # fmt: skip
