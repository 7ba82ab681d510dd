"""Figures of a run and the paper's Figs. 1-5. Reads only SimulationResult."""

from __future__ import annotations

from pathlib import Path

from ..base.outputs import atomic_path
from ..sim.result import SimulationResult
from .mpl import LazyPyplot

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
                fig.savefig(tmp, dpi=130, format=p.suffix[1:], bbox_inches="tight")  # legends outside included
    finally:
        plt.close(fig)
    return paths


def _legend(ax, fontsize: float = 7, **kw) -> None:
    """The legend beside the axes, to their right, never over the lines it labels."""
    ax.legend(fontsize=fontsize, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, **kw)


def _title(ax, text: str, width: int = 72) -> None:
    """A title wrapped to the figure's width (a long scenario name never runs off the figure)."""
    import textwrap

    ax.set_title("\n".join(textwrap.wrap(text, width)), fontsize=8.5)


def _plain_symlog(ax, values) -> None:
    """A symlog y axis whose linear range fits the data and whose ticks read as plain numbers
    (no "3.3x10^-1" or "-10^0"): ticks at powers of ten, labelled with %g."""
    import numpy as np
    from matplotlib.ticker import FuncFormatter, NullFormatter, SymmetricalLogLocator

    a = np.abs(np.asarray(values, dtype=float))
    a = a[np.isfinite(a) & (a > 0)]
    top = float(a.max()) if a.size else 1.0
    typical = float(np.median(a)) if a.size else 1.0
    lin = 10.0 ** np.floor(np.log10(max(min(typical, top / 10.0), 1e-12)))
    ax.set_yscale("symlog", linthresh=lin)
    ax.yaxis.set_major_locator(SymmetricalLogLocator(base=10, linthresh=lin))
    ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    ax.yaxis.set_minor_formatter(NullFormatter())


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
    _title(ax, f"{r.scenario.name} / {r.controller}: trajectory ({r.status.label} at {r.t_end:.4g} s)", 60)
    _legend(ax, 7)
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
    _legend(axs[0], 7)
    _onset(axs, r)
    _title(axs[0], f"{r.scenario.name} / {r.controller}: position and yaw")
    return _save(fig, out, stem)


def fig_velocity_error(r: SimulationResult, out: Path, stem: str = "fig3_velocity_error") -> list[Path]:
    """Fig. 3: velocity tracking errors."""
    fig, ax = plt.subplots(figsize=(7, 3.5))
    ve = r.vel_err
    for i in range(3):
        ax.plot(r.time, ve[:, i], lw=1, label=f"v_e,{AXES[i]}")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("v - v_r [m/s]")
    _legend(ax, 7)
    _onset([ax], r)
    _mark_end(ax, r)
    _title(ax, f"{r.scenario.name} / {r.controller}: velocity errors")
    return _save(fig, out, stem)


def fig_wrench(r: SimulationResult, out: Path, stem: str = "fig4_force_torque") -> list[Path]:
    """Fig. 4: applied thrust (8) and torque (9), logged every sim.log_dt (symlog scale for the torque)."""
    fig, axs = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    axs[0].plot(r.time, r["T_bar"], "b", lw=0.8, label="applied T_bar")
    axs[0].axhline(r.scenario.vehicle.mass * r.scenario.vehicle.gravity, color="k", ls="--", lw=0.8, label="m g")
    axs[0].set_ylabel("thrust [N]")
    _legend(axs[0], 7)
    tb = r["tau_bar"]
    for i in range(3):
        axs[1].plot(r.time, tb[:, i], lw=0.6, label=f"tau_bar,{AXES[i]}")
    _plain_symlog(axs[1], tb)
    axs[1].set_ylabel("torque [N m] (symlog)")
    axs[1].set_xlabel("t [s]")
    _legend(axs[1], 7)
    _onset(axs, r)
    _title(
        axs[0],
        f"{r.scenario.name} / {r.controller}: applied force and torque (samples every {r.scenario.sim.log_dt:g} s; "
        f"peaks over every control step are in metrics.json)",
    )
    return _save(fig, out, stem)


def fig_position_error(r: SimulationResult, out: Path, stem: str = "fig_position_error") -> list[Path]:
    """|p - p_r| and each axis's |error| (log scale), the settled window and the recovered threshold."""
    import numpy as np

    fig, ax = plt.subplots(figsize=(7, 4))
    e = r.pos_err
    floor = 1e-6
    ax.semilogy(r.time, np.maximum(np.linalg.norm(e, axis=1), floor), "k", lw=1.2, label="|p - p_r|")
    for i in range(3):
        ax.semilogy(r.time, np.maximum(np.abs(e[:, i]), floor), lw=0.7, label=f"|e_{AXES[i]}|")
    m = r.scenario.metrics
    w0 = r.scenario.faults.first_onset() + m.settle_time
    if w0 < r.t_end:
        ax.axvspan(w0, r.t_end, color="0.9", zorder=0, label="settled window (RMS of |p - p_r|)")
    ax.axhline(m.recovered_rms, color="g", ls="--", lw=0.8, label=f"recovered_rms = {m.recovered_rms:g} m")
    ax.set_xlabel("t [s]")
    ax.set_ylabel(f"position error [m] (floor {floor:g})")
    _legend(ax, 7)
    _onset([ax], r)
    _mark_end(ax, r)
    rms = r.metrics()["pos_err_rms_settled"]
    _title(ax, f"{r.scenario.name} / {r.controller}: position error ({r.status.label}; settled RMS "
               + (f"{rms:.4g} m)" if rms is not None else "none: no settled window)"))  # fmt: skip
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
    _legend(axs[0], 7)
    _onset(axs, runs[0])
    _title(axs[0], f"{runs[0].scenario.name}: z errors by controller")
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
    _legend(axs[0], 6)
    _onset(axs, runs[0])
    _title(axs[0], f"{runs[0].scenario.name}: position error and demanded torque (log scales; samples every sim.log_dt)")
    return _save(fig, out, stem)


def fig_rotors(r: SimulationResult, out: Path, stem: str = "fig_rotors") -> list[Path]:
    """Rotor commands after allocation and the thrusts the rotors produce, with the limits."""
    fig, axs = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    for j in range(r.n_rotors):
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
    _legend(axs[0], 6)
    _onset(axs, r)
    _title(axs[0], f"{r.scenario.name} / {r.controller}: rotor thrusts ({r.status.label})")
    return _save(fig, out, stem)


def _onset(axs, r: SimulationResult):
    """The first fault onset: a dotted line on every axis, labelled on the first."""
    onset = r.scenario.faults.first_onset()
    if 0.0 < onset <= r.scenario.sim.t_final:
        for k, ax in enumerate(axs):
            ax.axvline(onset, color="gray", ls=":", lw=0.8)
            if k == 0:
                ax.annotate(f"fault onset {onset:g} s", xy=(onset, 0.98), xycoords=("data", "axes fraction"),
                            rotation=90, fontsize=7, color="0.35", va="top", ha="right")  # fmt: skip


def run_figures(r: SimulationResult, out: Path) -> list[Path]:
    """The figures of a single run (Figs. 1-4 style)."""
    paths = []
    for f in (fig_trajectory, fig_position_error, fig_position_yaw, fig_velocity_error, fig_wrench):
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
        ax.axhline(f_lim, color="k", lw=0.6, ls=":", label=f"f_max = {f_lim:.3g} N")
    ax.set_ylabel("rotor command [N]")
    ax.set_xlabel("t [s]")
    _legend(ax, 6)
    _onset(np.atleast_1d(ax), runs[0])
    _title(ax, f"{runs[0].scenario.name}: largest (solid) and smallest (dashed) rotor command of each controller")
    return _save(fig, out, stem)
