"""``vtolftc campaign report DIR``: REPORT.md and figures of a stored campaign.

Per controller: runs, recovery rate (completed and after-fault RMS below the spec's
``recovered_rms``), mean, median, p95 and CVaR95 (the mean of the worst 5 %) of the after-fault
RMS and peak over the completed runs, the largest torque after 1 s and thrust over weight, and the
end statuses counted. Paired: for each other controller, the share of runs in which the first
controller of the spec has the lower after-fault RMS (a run that did not complete counts as
infinite; runs where both failed are ties and left out). With two grid keys: a map of the
recovery over the grid per controller, the recovered region's boundary drawn. Histograms of the
after-fault RMS.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..io.outputs import write_text
from ..sim.windows import SETTLE_S
from .campaign import read_rows


def _col(table, name: str) -> np.ndarray:
    if name not in table.column_names:
        return np.full(table.num_rows, np.nan)
    return np.array(table.column(name).to_pylist(), dtype=object)


def _num(a: np.ndarray) -> np.ndarray:
    return np.array([np.nan if v is None else float(v) for v in a])


def cvar95(x: np.ndarray) -> float:
    """Mean of the worst 5 % (at least one value)."""
    x = np.sort(x[np.isfinite(x)])
    if x.size == 0:
        return float("nan")
    k = max(1, int(np.ceil(0.05 * x.size)))
    return float(x[-k:].mean())


def summary(table, recovered_rms: float) -> dict[str, dict]:
    """The per-controller figures of the report (what REPORT.md prints), from the rows."""
    ctrl = _col(table, "controller")
    status = _col(table, "status")
    rms = _num(_col(table, "pos_err_rms_after_fault"))
    peak = _num(_col(table, "pos_err_peak_after_fault"))
    thrust = _num(_col(table, "thrust_max_over_weight"))
    torque = np.array([np.nan if v is None else max(v) for v in _col(table, "torque_max_abs_after_1s")])
    out = {}
    for c in dict.fromkeys(ctrl.tolist()):
        sel = ctrl == c
        done = sel & (status == "completed")
        rec = done & (rms < recovered_rms)
        statuses: dict[str, int] = {}
        for s in status[sel]:
            statuses[s] = statuses.get(s, 0) + 1
        r, p = rms[done], peak[done]
        r, p = r[np.isfinite(r)], p[np.isfinite(p)]
        t_done, f_done = torque[done], thrust[done]
        t_done, f_done = t_done[np.isfinite(t_done)], f_done[np.isfinite(f_done)]
        out[c] = {
            "runs": int(sel.sum()),
            "recovered": int(rec.sum()),
            "recovery_rate": float(rec.sum() / max(sel.sum(), 1)),
            "rms_mean": float(np.mean(r)) if r.size else float("nan"),
            "rms_median": float(np.median(r)) if r.size else float("nan"),
            "rms_p95": float(np.percentile(r, 95)) if r.size else float("nan"),
            "rms_cvar95": cvar95(r),
            "peak_median": float(np.median(p)) if p.size else float("nan"),
            "peak_p95": float(np.percentile(p, 95)) if p.size else float("nan"),
            "peak_cvar95": cvar95(p),
            "torque_max_after_1s_p95": float(np.percentile(t_done, 95)) if t_done.size else float("nan"),
            "thrust_over_weight_p95": float(np.percentile(f_done, 95)) if f_done.size else float("nan"),
            "statuses": statuses,
            "no_window": int((done & ~np.isfinite(rms)).sum()),  # completed before onset + SETTLE_S: no RMS
        }
    return out


def paired(table, first: str) -> dict[str, dict]:
    """``first`` against each other controller, run by run: wins, losses, ties."""
    ctrl = _col(table, "controller")
    run = _col(table, "run")
    status = _col(table, "status")
    rms = _num(_col(table, "pos_err_rms_after_fault"))
    score = np.where((status == "completed") & np.isfinite(rms), rms, np.inf)
    by = {}
    for c, r, s in zip(ctrl, run, score, strict=True):
        by.setdefault(c, {})[r] = s
    out = {}
    mine = by.get(first, {})
    for c, theirs in by.items():
        if c == first:
            continue
        wins = losses = ties = 0
        for r, s in mine.items():
            if r not in theirs:
                continue
            o = theirs[r]
            if s < o:
                wins += 1
            elif o < s:
                losses += 1
            else:
                ties += 1
        n = wins + losses
        out[c] = {"wins": wins, "losses": losses, "ties": ties, "win_rate": wins / n if n else float("nan")}
    return out


def report(out: str | Path) -> Path:
    """Write REPORT.md, summary.json and the figures into the campaign folder ``out``."""
    out = Path(out)
    table = read_rows(out)
    man = json.loads((out / "campaign.json").read_text())
    thr = float(man["recovered_rms"])
    ctrls = man["controllers"]
    summ = summary(table, thr)
    pair = paired(table, ctrls[0])
    figs = _figures(out, table, man, thr)
    L = [f"# Campaign {man['name']}\n"]
    L.append(f"Base `{man['base']}`; {table.num_rows} rows of {man['runs']} runs x {len(ctrls)} controllers "
             f"({', '.join(ctrls)}); recovered: completed and after-fault RMS < {thr:g} m.\n")  # fmt: skip
    L.append(
        "| controller | runs | recovered | rate | RMS mean | median | p95 | CVaR95 | peak p95 | torque p95 [N m] | T/W p95 |"
    )
    L.append("|---|---|---|---|---|---|---|---|---|---|---|")
    for c, s in summ.items():
        L.append(
            f"| {c} | {s['runs']} | {s['recovered']} | {100 * s['recovery_rate']:.1f} % | {s['rms_mean']:.4g} | "
            f"{s['rms_median']:.4g} | {s['rms_p95']:.4g} | {s['rms_cvar95']:.4g} | {s['peak_p95']:.4g} | "
            f"{s['torque_max_after_1s_p95']:.4g} | {s['thrust_over_weight_p95']:.3g} |"
        )
    L.append("\nRMS and peak figures are over the completed runs (after-fault RMS of abs(p - p_r), m).\n")
    empty = {c: s["no_window"] for c, s in summ.items() if s["no_window"]}
    if empty:
        L.append(f"**The after-fault window [onset + {SETTLE_S:g} s, t_final] was empty** in completed runs ("
                 + ", ".join(f"{c} {n}" for c, n in empty.items()) + "): they have no RMS and none counts as "
                 "recovered; a longer sim.t_final or an earlier onset gives them one.\n")  # fmt: skip
    L.append("End statuses:\n")
    for c, s in summ.items():
        L.append(f"- {c}: " + ", ".join(f"{k} {v}" for k, v in sorted(s["statuses"].items())))
    if pair:
        L.append(f"\nPaired, run by run ({ctrls[0]} vs each; lower after-fault RMS wins, a failed run is infinite):\n")
        for c, p in pair.items():
            L.append(f"- vs {c}: {ctrls[0]} wins {p['wins']}, loses {p['losses']}, ties {p['ties']}"
                     f" (win rate {100 * p['win_rate']:.1f} %)")  # fmt: skip
    if figs:
        L.append("\n## Figures\n")
        for f in figs:
            L.append(f"![{f.stem}]({f.name})")
    path = out / "REPORT.md"
    write_text(path, "\n".join(L) + "\n")
    write_text(out / "summary.json", json.dumps({"summary": summ, "paired": pair}, indent=2, default=str) + "\n")
    return path


def _figures(out: Path, table, man: dict, thr: float) -> list[Path]:
    from ..io.mpl import pyplot
    from ..io.outputs import atomic_path

    plt = pyplot()

    paths = []
    ctrl = _col(table, "controller")
    status = _col(table, "status")
    rms = _num(_col(table, "pos_err_rms_after_fault"))
    fig, ax = plt.subplots(figsize=(7, 4))
    finite = rms[np.isfinite(rms) & (rms > 0)]
    if finite.size:
        bins = np.logspace(np.log10(finite.min()), np.log10(finite.max()) + 1e-9, 40)
        for c in dict.fromkeys(ctrl.tolist()):
            sel = (ctrl == c) & np.isfinite(rms) & (rms > 0)
            ax.hist(rms[sel], bins=bins, alpha=0.5, label=f"{c} ({int((ctrl == c).sum() - sel.sum())} not completed)")
        ax.set_xscale("log")
        ax.axvline(thr, color="k", ls="--", lw=1, label=f"recovered < {thr:g} m")
        ax.set_xlabel("after-fault RMS of |p - p_r| [m]")
        ax.set_ylabel("runs")
        ax.legend(fontsize=8)
        p = out / "rms_histogram.png"
        with atomic_path(p) as tmp:
            fig.savefig(tmp, dpi=110, bbox_inches="tight", format="png")
        paths.append(p)
    plt.close(fig)
    grid = man.get("grid", [])
    if len(grid) == 2:
        gx = _num(_col(table, f"param.{grid[0]}"))
        gy = _num(_col(table, f"param.{grid[1]}"))
        xs, ys = np.unique(gx), np.unique(gy)
        names = list(dict.fromkeys(ctrl.tolist()))
        fig, axes = plt.subplots(1, len(names), figsize=(5 * len(names), 4.2), squeeze=False)
        for ax, c in zip(axes[0], names, strict=True):
            m = np.full((ys.size, xs.size), np.nan)
            for i, x in enumerate(xs):
                for j, y in enumerate(ys):
                    sel = (ctrl == c) & (gx == x) & (gy == y)
                    if sel.any():
                        ok = (status[sel] == "completed") & (rms[sel] < thr)
                        m[j, i] = ok.mean()
            im = ax.pcolormesh(xs, ys, m, vmin=0, vmax=1, cmap="RdYlGn", shading="nearest")
            if np.nanmin(m) < 0.5 < np.nanmax(m):
                ax.contour(xs, ys, m, levels=[0.5], colors="k", linewidths=1.5)
            ax.set_title(f"{c}: recovered share")
            ax.set_xlabel(grid[0])
            ax.set_ylabel(grid[1])
            _bounds(ax, man, grid)
        fig.colorbar(im, ax=axes[0].tolist(), shrink=0.8)
        p = out / "recovery_map.png"
        with atomic_path(p) as tmp:
            fig.savefig(tmp, dpi=110, bbox_inches="tight", format="png")
        plt.close(fig)
        paths.append(p)
    return paths


def _bounds(ax, man: dict, grid: list[str]) -> None:
    """The law's bounds eps_bar / eps_bar_tau drawn where the map's axes are those losses."""
    b = man.get("law_bounds", {})
    lines = {"faults.eps": b.get("eps_bar"), "faults.eps_tau": b.get("eps_bar_tau")}
    if lines.get(grid[0]) is not None:
        ax.axvline(lines[grid[0]], color="b", ls=":", lw=1.5)
    if lines.get(grid[1]) is not None:
        ax.axhline(lines[grid[1]], color="b", ls=":", lw=1.5)
