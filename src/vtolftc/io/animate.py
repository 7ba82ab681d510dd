"""``vtolftc animate RUN_DIR [--out FILE.gif|FILE.mp4]``: a 3-D animation of a saved run.

The vehicle is drawn as its frame (an arm from the centre to each rotor, to scale or enlarged to be seen)
turned by the logged attitude, each rotor a dot with its thrust as an arrow along its own axis (length
in proportion to the thrust over f_max, or over the hover thrust without rotor limits), a faulted
rotor in red from its onset; the reference and the flown trail; the time. GIF through Pillow (a
Matplotlib dependency); MP4 through the ``imageio-ffmpeg`` extra (``pip install -e '.[animation]'``).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..base.outputs import OutputFolder, atomic_path
from ..errors import ConfigError, OutputError
from ..model import airframe
from .mpl import pyplot

MAX_FRAMES = 200
FPS = 15


def _rot(q) -> np.ndarray:
    w, x, y, z = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])  # fmt: skip


def frame(p, q, body: np.ndarray, axes: np.ndarray, thrust, full: float, length: float):
    """One frame's geometry, earth frame: each rotor's arm from the centre ``p`` (n, 2, 3: centre, rotor),
    for the attitude ``q`` (body to earth, w first), the rotors at ``body`` (n, 3, body frame, as drawn) and
    each one's thrust arrow (n, 2, 3: rotor, tip) along its own axis ``axes`` (n, 3), ``length`` at a thrust
    of ``full`` (a NaN thrust: no arrow to draw)."""
    r = _rot(q)
    pts = p + body @ r.T
    arms = np.stack([np.broadcast_to(p, pts.shape), pts], axis=1)
    tips = pts + (axes @ r.T) * (np.asarray(thrust, dtype=float) / full * length)[:, None]
    return arms, np.stack([pts, tips], axis=1)


def animate(run_dir: str | Path, out: str | Path | None = None, progress=None) -> Path:
    """Write the animation of the run saved in ``run_dir``; returns its path. ``progress(i, n)``
    is called after each frame i of n."""
    from ..scenario.config import load_scenario

    d = Path(run_dir)
    if not (d / "timeseries.npz").is_file() or not (d / "scenario.toml").is_file():
        raise OutputError(f"'{d}': not a run folder (it needs the timeseries.npz and scenario.toml of `vtolftc run`)")
    path = Path(out) if out is not None else d / "animation.gif"
    kind = path.suffix.lower()
    if kind not in (".gif", ".mp4"):
        raise ConfigError("--out", str(path), "a file ending in .gif or .mp4")
    if kind == ".mp4":
        try:
            import imageio_ffmpeg
        except ImportError:
            raise ConfigError(
                "--out", str(path), "a .gif, or the animation extra for .mp4: pip install -e '.[animation]'"
            ) from None
        pyplot().rcParams["animation.ffmpeg_path"] = imageio_ffmpeg.get_ffmpeg_exe()
    if not path.parent.is_dir():
        raise OutputError(f"--out {path}: the folder {path.parent} does not exist")
    scn = load_scenario(d / "scenario.toml")
    with np.load(d / "timeseries.npz") as z:
        series = {k: z[k] for k in ("t", "p", "q", "p_r", "rotor_thrust")}
    inside = path.resolve().parent == d.resolve()
    folder = OutputFolder(d, "RUN_DIR", clean=False) if inside else None
    if folder is not None:
        folder.open()
    try:
        render(scn, series, path, progress)
    finally:
        if folder is not None:
            folder.close()
    return path


def render(scn, series: dict, path: Path, progress=None, max_frames: int = MAX_FRAMES) -> Path:
    """Draw the animation of ``series`` (t, p, q, p_r, rotor_thrust, as logged) of scenario ``scn``
    into ``path`` (.gif or .mp4), written atomically, in at most ``max_frames`` frames (about 80 ms
    each on two cores); ``progress(i, n)`` after each frame."""

    plt = pyplot()  # first: it chooses Matplotlib's folder before Matplotlib is imported
    from matplotlib import animation

    kind = Path(path).suffix.lower()
    t, p, q, pr = series["t"], series["p"], series["q"], series["p_r"]
    v, a = scn.vehicle, scn.actuators
    n = v.n_rotors
    thrust = series.get("rotor_thrust")
    if thrust is None or not np.any(thrust):
        thrust = np.full((t.size, n), np.nan)  # no rotor stage: no arrows
    full = a.f_max(v) if a.model == "rotors" else v.mass * v.gravity / n
    reach = float(np.linalg.norm(airframe.positions(v), axis=1).max())  # the frame's size: its farthest rotor
    extent = float(max(np.ptp(np.vstack([p, pr]), axis=0).max(), 4 * reach))
    scale = max(1.0, 0.06 * extent / reach)  # enlarged so that the frame is seen
    body = airframe.positions(v) * scale
    axes_b = airframe.axes(v)
    f = scn.faults
    onsets = f.rotor_onsets()
    faulted = [
        j for j in range(n)
        if f.rotor_mode[j] != "ok" or str(f.rotor_eps[j]) not in ("0", "0.0") or str(f.rotor_bias[j]) not in ("0", "0.0")
    ]  # fmt: skip
    step = max(1, math.ceil(t.size / max_frames))
    frames = range(0, t.size, step)

    fig = plt.figure(figsize=(6.4, 5.4))
    ax = fig.add_subplot(projection="3d")
    lo, hi = np.vstack([p, pr]).min(axis=0), np.vstack([p, pr]).max(axis=0)
    mid, half = (lo + hi) / 2, max(np.ptp(np.vstack([p, pr]), axis=0).max() / 2, 2 * scale * reach)
    ax.set_xlim(mid[0] - half, mid[0] + half)
    ax.set_ylim(mid[1] - half, mid[1] + half)
    ax.set_zlim(mid[2] - half, mid[2] + half)
    from matplotlib.lines import Line2D
    from matplotlib.ticker import MaxNLocator

    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):  # a few ticks, small: no label runs into the next
        axis.set_major_locator(MaxNLocator(4))
    ax.tick_params(labelsize=7)
    ax.set_xlabel("x [m]", fontsize=8)
    ax.set_ylabel("y [m]", fontsize=8)
    ax.set_zlabel("z [m]", fontsize=8)
    ax.plot(pr[:, 0], pr[:, 1], pr[:, 2], "k--", lw=0.8, label="reference")
    (trail,) = ax.plot([], [], [], "b-", lw=1.2, label="flown")
    arms = [ax.plot([], [], [], "k-", lw=2)[0] for _ in range(n)]
    dots = [ax.plot([], [], [], "o", ms=6)[0] for _ in range(n)]
    arrows = [ax.plot([], [], [], "-", lw=2)[0] for _ in range(n)]
    stamp = ax.text2D(0.02, 0.95, "", transform=ax.transAxes)
    rotor_keys = [
        Line2D([], [], color="green", marker="o", lw=2, label="rotor, thrust arrow"),
        Line2D([], [], color="red", marker="o", lw=2, label="faulted rotor (from its onset)"),
    ]
    ax.legend(handles=[*ax.get_legend_handles_labels()[0], *rotor_keys], loc="upper right", fontsize=7)
    ax.set_title(f"{scn.name}" + (f" (frame enlarged x{scale:.1f})" if scale > 1.05 else ""), fontsize=9)

    def draw(k):
        arm_segs, arrow_segs = frame(p[k], q[k], body, axes_b, thrust[k], full, 2 * scale * reach)
        trail.set_data_3d(p[: k + 1, 0], p[: k + 1, 1], p[: k + 1, 2])
        for j in range(n):
            bad = j in faulted and t[k] >= onsets[j]
            color = "red" if bad else "green"
            arms[j].set_data_3d(*arm_segs[j].T)
            dots[j].set_data_3d(*arm_segs[j, 1:].T)
            dots[j].set_color(color)
            arrows[j].set_data_3d(*arrow_segs[j].T)
            arrows[j].set_color(color)
        stamp.set_text(f"t = {t[k]:6.2f} s")
        return [trail, *arms, *dots, *arrows, stamp]

    anim = animation.FuncAnimation(fig, draw, frames=frames, blit=False)
    writer = animation.PillowWriter(fps=FPS) if kind == ".gif" else animation.FFMpegWriter(fps=FPS)
    try:
        with atomic_path(path) as tmp:  # the temporary name keeps the suffix the writer needs
            anim.save(tmp, writer=writer, progress_callback=progress)
    finally:
        plt.close(fig)
    return Path(path)
