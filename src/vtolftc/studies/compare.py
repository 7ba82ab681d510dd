"""``vtolftc compare``: one scenario flown by several controllers, side by side.

Every controller flies the same scenario (same vehicle, faults, disturbance, reference). Each
run keeps its own outputs in ``DIR/<controller>/``; ``DIR/COMPARE.md`` holds one table of the
metrics side by side and the overlay figures (position error, demanded torque, rotor commands).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..control.registry import spec as controller_spec
from ..io import plots
from ..io.outputs import OutputFolder, write_text
from ..scenario.config import Scenario
from ..sim.result import SimulationResult
from ..sim.run import simulate
from .reproduce import fmt_value

TABLE_KEYS = (
    "status",
    "t_end",
    "pos_err_rms_after_fault",
    "pos_err_peak_after_fault",
    "pos_err_final",
    "yaw_err_final",
    "thrust_max_over_weight",
    "torque_max_abs_after_1s",
    "torque_reversals_per_s",
    "rotor_utilisation_max_after_fault",
    "rotor_saturation_fraction",
    "rotor_saturation_fraction_after_1s",
    "unallocated_max_abs",
    "steps_per_s",
)


@dataclass(frozen=True)
class CompareOutcome:
    runs: dict[str, SimulationResult]
    table: str
    interrupted: bool


def table(runs: dict[str, SimulationResult]) -> str:
    """The metrics of every run side by side, as a Markdown table."""
    ms = {k: r.metrics() for k, r in runs.items()}
    lines = ["| metric | " + " | ".join(ms) + " |", "|---|" + "---|" * len(ms)]
    for key in TABLE_KEYS:
        if any(key in m for m in ms.values()):
            lines.append(f"| {key} | " + " | ".join(fmt_value(m.get(key)) for m in ms.values()) + " |")
    return "\n".join(lines) + "\n"


def compare(
    scenario: Scenario, controllers: list[str], out_dir: str | Path, stop=None, progress=print, progress_factory=None
) -> CompareOutcome:
    """Fly ``scenario`` with each of ``controllers`` and write their runs, the table and the figures."""
    for name in controllers:
        controller_spec(name)  # an unknown name is refused before anything is written
    if len(set(controllers)) != len(controllers):
        from ..errors import ConfigError

        raise ConfigError("--controllers", ",".join(controllers), "each controller once")
    out = Path(out_dir)
    runs: dict[str, SimulationResult] = {}
    with OutputFolder(out, "--out"):
        for i, name in enumerate(controllers, 1):
            progress(f"[{i}/{len(controllers)}] {scenario.name} with {name} ...")
            bar = progress_factory(f"[{i}/{len(controllers)}] {name}") if progress_factory else None
            try:
                r = simulate(scenario, name, stop=stop, progress=bar)
            finally:
                if bar is not None:
                    bar.done()
            r.save(out / name)
            runs[name] = r
            progress(f"      {r.status.label} at t = {r.t_end:.4g} s")
            if r.status.label == "interrupted":
                return CompareOutcome(runs, table(runs), True)
        rs = list(runs.values())
        plots.fig_error_comparison(rs, out, "position_error_and_torque")
        plots.fig_comparison(rs, out, "z_errors")
        if any(r.rotor_stage for r in rs):
            plots.fig_rotor_comparison(rs, out, "rotor_commands")
        text = table(runs)
        head = (
            f"# {scenario.name}: {', '.join(controllers)}\n\n{scenario.description}\n\n"
            "Every controller flew the same scenario; each run's own files are in its folder.\n\n"
        )
        figs = "\n![errors](position_error_and_torque.png)\n\n![z](z_errors.png)\n"
        if any(r.rotor_stage for r in rs):
            figs += "\n![rotors](rotor_commands.png)\n"
        write_text(out / "COMPARE.md", head + text + figs)
    return CompareOutcome(runs, text, False)
