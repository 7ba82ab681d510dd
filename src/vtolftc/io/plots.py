"""Figures of a run and the paper's Figs. 1-5. Reads only SimulationResult."""

from __future__ import annotations

from pathlib import Path

from ..sim.result import SimulationResult
from .mpl import LazyPyplot
from .outputs import atomic_path

plt = LazyPyplot()  # matplotlib.pyplot, imported when the first figure is drawn

AXES = ("x", "y", "z")


def _save(fig, out: Path, stem: str) -> list[Path]:
    """PNG and PDF of ``fig``, each written under a temporary name and renamed into place."""
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / f"{stem}.png", out / f"{stem}.pdf"]
    try:
        fig.tight_layout()
        for p in paths:
            with atomic_path(p) as tmp:
                fig.savefig(tmp, dpi=130, format=p.suffix[1:])
    finally:
        plt.close(fig)
    return paths


def _mark_end(ax, r: SimulationResult):
    if r.status.label != "completed":
        ax.axvline(r.t_end, color="r", ls=":", lw=1)
        ax.text(r.t_end, ax.get_ylim()[1], f" stopped: {r.status.label}", color="r", fontsize=7, va="top")


def fig_trajectory(r: SimulationResult, out: Path, stem: str = "fig1_trajectory") -> list[Path]:
    """Fig. 1: the 3-D path against the reference."""
    fig = plt.figure(figsize=(6, 5))
    ax = fig.add_subplot(projection="3d")
    p, pr = r["p"], r["p_r"]
    ax.plot(pr[:, 0], pr[:, 1], pr[:, 2], "k--", lw=1, label="reference")
    ax.plot(p[:, 0], p[:, 1], p[:, 2], "b", lw=1.2, label=f"{r.controller}")
    ax.scatter(*p[0], color="g", s=15, label="start")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.set_title(f"{r.scenario.name}: trajectory ({r.status.label} at {r.t_end:.2f} s)", fontsize=9)
    ax.legend(fontsize=7)
    return _save(fig, out, stem)


def fig_position_yaw(r: SimulationResult, out: Path, stem: str = "fig2_position_yaw") -> list[Path]:
    """Fig. 2: position and yaw against the reference."""
    fig, axs = plt.subplots(4, 1, figsize=(7, 8), sharex=True)
    t = r.time
    for i in range(3):
        axs[i].plot(t, r["p_r"][:, i], "k--", lw=1, label="reference")
        axs[i].plot(t, r["p"][:, i], "b", lw=1, label=r.controller)
        axs[i].set_ylabel(f"p_{AXES[i]} [m]")
    axs[3].plot(t, r["psi_r"], "k--", lw=1)
    axs[3].plot(t, r["gamma"][:, 2], "b", lw=1)
    axs[3].set_ylabel("psi [rad]")
    axs[3].set_xlabel("t [s]")
    axs[0].legend(fontsize=7)
    _onset(axs, r)
    axs[0].set_title(f"{r.scenario.name}: position and yaw", fontsize=9)
    return _save(fig, out, stem)


def fig_velocity_error(r: SimulationResult, out: Path, stem: str = "fig3_velocity_error") -> list[Path]:
    """Fig. 3: velocity tracking errors."""
    fig, ax = plt.subplots(figsize=(7, 3.5))
    ve = r.vel_err
    for i in range(3):
        ax.plot(r.time, ve[:, i], lw=1, label=f"v_e,{AXES[i]}")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("v - v_r [m/s]")
    ax.legend(fontsize=7)
    _onset([ax], r)
    _mark_end(ax, r)
    ax.set_title(f"{r.scenario.name}: velocity errors", fontsize=9)
    return _save(fig, out, stem)


def fig_wrench(r: SimulationResult, out: Path, stem: str = "fig4_force_torque") -> list[Path]:
    """Fig. 4: applied thrust (8) and torque (9), logged every sim.log_dt (symlog scale for the torque)."""
    fig, axs = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    axs[0].plot(r.time, r["T_bar"], "b", lw=0.8, label="applied T_bar")
    axs[0].axhline(r.scenario.vehicle.mass * r.scenario.vehicle.gravity, color="k", ls="--", lw=0.8, label="m g")
    axs[0].set_ylabel("thrust [N]")
    axs[0].legend(fontsize=7)
    tb = r["tau_bar"]
    for i in range(3):
        axs[1].plot(r.time, tb[:, i], lw=0.6, label=f"tau_bar,{AXES[i]}")
    axs[1].set_yscale("symlog", linthresh=1.0)
    axs[1].set_ylabel("torque [N m] (symlog)")
    axs[1].set_xlabel("t [s]")
    axs[1].legend(fontsize=7)
    _onset(axs, r)
    axs[0].set_title(
        f"{r.scenario.name}: applied force and torque (samples every {r.scenario.sim.log_dt:g} s; "
        f"peaks over every control step are in metrics.json)",
        fontsize=8,
    )
    return _save(fig, out, stem)


def fig_comparison(runs: list[SimulationResult], out: Path, stem: str = "fig5_z_comparison") -> list[Path]:
    """Fig. 5: z position and velocity errors of several controllers."""
    fig, axs = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    for r in runs:
        axs[0].plot(r.time, r.pos_err[:, 2], lw=1, label=f"{r.controller} ({r.status.label})")
        axs[1].plot(r.time, r.vel_err[:, 2], lw=1, label=r.controller)
    axs[0].set_ylabel("p_z - p_r,z [m]")
    axs[1].set_ylabel("v_z - v_r,z [m/s]")
    axs[1].set_xlabel("t [s]")
    axs[0].legend(fontsize=7)
    _onset(axs, runs[0])
    axs[0].set_title(f"{runs[0].scenario.name}: z errors by controller", fontsize=9)
    return _save(fig, out, stem)


def _label(r: SimulationResult) -> str:
    return f"{r.scenario.name} / {r.controller} ({r.status.label})"


def fig_error_comparison(runs: list[SimulationResult], out: Path, stem: str) -> list[Path]:
    """Position error norm and the largest |tau_n| component of several runs (log scales)."""
    import numpy as np

    fig, axs = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    for r in runs:
        axs[0].semilogy(r.time, np.maximum(np.linalg.norm(r.pos_err, axis=1), 1e-6), lw=1, label=_label(r))
        axs[1].semilogy(r.time, np.maximum(np.abs(r["tau_n"]).max(axis=1), 1e-6), lw=0.7, label=_label(r))
    axs[0].set_ylabel("|p - p_r| [m]")
    axs[1].set_ylabel("max_i |tau_n,i| [N m]")
    axs[1].set_xlabel("t [s]")
    axs[0].legend(fontsize=6)
    _onset(axs, runs[0])
    axs[0].set_title("position error and demanded torque (log scales; samples every sim.log_dt)", fontsize=8)
    return _save(fig, out, stem)


def fig_rotors(r: SimulationResult, out: Path, stem: str = "fig_rotors") -> list[Path]:
    """Rotor commands after allocation and the thrusts the rotors produce, with the limits."""
    fig, axs = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    for j in range(4):
        axs[0].plot(r.time, r["rotor_cmd"][:, j], lw=0.8, label=f"f_{j + 1}")
        axs[1].plot(r.time, r["rotor_thrust"][:, j], lw=0.8, label=f"f_{j + 1}")
    a = r.scenario.actuators
    if a.model == "rotors":
        for ax in axs:
            ax.axhline(a.f_max(r.scenario.vehicle), color="r", ls="--", lw=0.8, label="f_max")
            ax.axhline(a.f_min, color="r", ls=":", lw=0.8, label="f_min")
    axs[0].set_ylabel("command [N]")
    axs[1].set_ylabel("produced [N]")
    axs[1].set_xlabel("t [s]")
    axs[0].legend(fontsize=6, ncol=3)
    _onset(axs, r)
    axs[0].set_title(f"{r.scenario.name} / {r.controller}: rotor thrusts ({r.status.label})", fontsize=9)
    return _save(fig, out, stem)


def _onset(axs, r: SimulationResult):
    onset = r.scenario.faults.first_onset()
    if 0.0 < onset <= r.scenario.sim.t_final:
        for ax in axs:
            ax.axvline(onset, color="gray", ls=":", lw=0.8)


def run_figures(r: SimulationResult, out: Path) -> list[Path]:
    """The figures of a single run (Figs. 1-4 style)."""
    paths = []
    for f in (fig_trajectory, fig_position_yaw, fig_velocity_error, fig_wrench):
        paths += f(r, out)
    if r.rotor_stage:
        paths += fig_rotors(r, out)
    return paths


def fig_rotor_comparison(runs: list[SimulationResult], out: Path, stem: str = "rotor_commands") -> list[Path]:
    """Each run's largest and smallest rotor command over time (runs with a rotor stage only)."""
    import numpy as np

    fig, ax = plt.subplots(1, 1, figsize=(7, 3.5))
    for r in runs:
        if r.rotor_stage:
            cmd = r["rotor_cmd"]
            line = ax.plot(r.time, cmd.max(axis=1), lw=0.8, label=f"{_label(r)} max")[0]
            ax.plot(r.time, cmd.min(axis=1), lw=0.8, ls="--", color=line.get_color())
    f_lim = runs[0].metrics().get("rotor_f_max")
    if f_lim is not None:
        ax.axhline(f_lim, color="k", lw=0.6, ls=":")
    ax.set_ylabel("rotor command [N] (max solid, min dashed)")
    ax.set_xlabel("t [s]")
    ax.legend(fontsize=6)
    _onset(np.atleast_1d(ax), runs[0])
    return _save(fig, out, stem)
