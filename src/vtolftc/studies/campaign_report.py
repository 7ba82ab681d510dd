"""``vtolftc campaign report DIR``: REPORT.md and figures of a stored campaign.

REPORT.md opens with what was flown (base scenario, the law sized from the airframe or not, the
controllers), the headline (recovery rate per controller, the first controller's paired wins)
and where each law stops (``where_it_stops``). Then, per controller: runs, completed, recovered
(completed and settled RMS below the spec's ``recovered_rms``), mean, median, p95 and CVaR95
(the mean of the worst 5 %) of the settled RMS (``pos_err_rms_settled``, over [onset +
metrics.settle_time, t_final]) and of the peak after the onset, over the completed runs; the
largest torque after 1 s and thrust over weight; the end statuses counted. Paired: for each other
controller, the share of runs in which the first controller of the spec has the lower settled
RMS (a run that did not complete counts as infinite; runs where both failed are ties and left
out). With two grid keys: a map of the recovered share over the grid per controller, and every
controller's 0.5 boundary on one shared plot, with the law's bounds. A histogram of the settled
RMS of the completed runs: the same runs the table counts. A run whose sampled scenario was refused
(status ``invalid``) was flown by no law: it is counted apart, with its reason, and in no rate or figure.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..base.outputs import write_text
from ..io import fmt
from .campaign import read_rows


def _col(table, name: str) -> np.ndarray:
    if name not in table.column_names:
        return np.full(table.num_rows, np.nan)
    return np.array(table.column(name).to_pylist(), dtype=object)


def _num(a: np.ndarray) -> np.ndarray:
    return np.array([np.nan if v is None else float(v) for v in a])


def _numeric(a: np.ndarray) -> bool:
    """Whether every value of a column is a number (or missing): a varied key such as vehicle.layout is not."""
    return all(v is None or (isinstance(v, (int, float)) and not isinstance(v, bool)) for v in a)


def by_value(table, man: dict, thr: float) -> dict[str, dict[str, dict[str, float]]]:
    """The recovered share per controller for each value of each grid key: {key: {value: {controller:
    share}}} (what REPORT.md tabulates where the grid has a key that is no number or more than two keys)."""
    ctrl = _col(table, "controller")
    rec = _recovered(table, thr)
    names = list(dict.fromkeys(ctrl.tolist()))
    out = {}
    for k in man.get("grid", []):
        col = _col(table, f"param.{k}")
        vals = list(dict.fromkeys(col.tolist()))
        out[k] = {str(v): {c: float(rec[(ctrl == c) & (col == v)].mean()) for c in names} for v in vals}
    return out


def cvar95(x: np.ndarray) -> float:
    """Mean of the worst 5 % (at least one value)."""
    x = np.sort(x[np.isfinite(x)])
    if x.size == 0:
        return float("nan")
    k = max(1, int(np.ceil(0.05 * x.size)))
    return float(x[-k:].mean())


def _rms(table) -> np.ndarray:
    """The settled RMS of every row (``pos_err_rms_after_fault`` in campaigns stored before it was named so)."""
    name = "pos_err_rms_settled" if "pos_err_rms_settled" in table.column_names else "pos_err_rms_after_fault"
    return _num(_col(table, name))


def _recovered(table, recovered_rms: float) -> np.ndarray:
    """Completed and settled RMS below the threshold, row by row (what every count of the report uses)."""
    return (_col(table, "status") == "completed") & (_rms(table) < recovered_rms)


def summary(table, recovered_rms: float) -> dict[str, dict]:
    """The per-controller figures of the report (what REPORT.md prints), from the rows."""
    ctrl = _col(table, "controller")
    status = _col(table, "status")
    rms = _rms(table)
    peak = _num(_col(table, "pos_err_peak_after_fault"))
    thrust = _num(_col(table, "thrust_max_over_weight"))
    torque = np.array([np.nan if v is None else max(v) for v in _col(table, "torque_max_abs_after_1s")])
    recovered = _recovered(table, recovered_rms)
    out = {}
    for c in dict.fromkeys(ctrl.tolist()):
        sel = ctrl == c
        done = sel & (status == "completed")
        rec = sel & recovered
        statuses: dict[str, int] = {}
        for s in status[sel]:
            statuses[s] = statuses.get(s, 0) + 1
        r, p = rms[done], peak[done]
        r, p = r[np.isfinite(r)], p[np.isfinite(p)]
        t_done, f_done = torque[done], thrust[done]
        t_done, f_done = t_done[np.isfinite(t_done)], f_done[np.isfinite(f_done)]
        out[c] = {
            "runs": int(sel.sum()),
            "completed": int(done.sum()),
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
            "no_window": int((done & ~np.isfinite(rms)).sum()),  # completed with no settled window: no RMS
            "rms_over": int(r.size),  # the completed runs with a settled window the RMS figures are taken over
            "peak_over": int(p.size),  # the completed runs the peak figures are taken over
            "torque_over": int(t_done.size),
        }
    return out


def paired(table, first: str, recovered_rms: float) -> dict[str, dict]:
    """``first`` against each other controller, run by run, decided on ``recovered`` first: a run that
    recovered beats one that did not; of two that recovered the lower settled RMS wins; two that did
    not recover both failed (a completed run 50 m off does not beat one that left the position
    limit), counted apart from the ties of equal RMS."""
    ctrl = _col(table, "controller")
    run = _col(table, "run")
    rec = _recovered(table, recovered_rms)
    score = np.where(rec, _rms(table), np.inf)  # inf: not recovered
    by = {}
    for c, r, s in zip(ctrl, run, score, strict=True):
        by.setdefault(c, {})[r] = s
    out = {}
    mine = by.get(first, {})
    for c, theirs in by.items():
        if c == first:
            continue
        wins = losses = ties = failed = 0
        for r, s in mine.items():
            if r not in theirs:
                continue
            o = theirs[r]
            if s == o == np.inf:
                failed += 1
            elif s < o:
                wins += 1
            elif o < s:
                losses += 1
            else:
                ties += 1
        n = wins + losses
        out[c] = {"wins": wins, "losses": losses, "ties": ties, "both_failed": failed,
                  "win_rate": wins / n if n else float("nan")}  # fmt: skip
    return out


def _settle_text(table) -> str:
    st = _num(_col(table, "settle_time"))
    st = np.unique(st[np.isfinite(st)])
    return f"{st[0]:g} s" if st.size == 1 else ("metrics.settle_time" if st.size == 0 else f"{st.min():g}-{st.max():g} s")


def _pct(x: float) -> str:
    return "-" if not np.isfinite(x) else f"{100 * x:.1f} %"


REFUSED = "invalid"  # the status of a run whose sampled scenario was not allowed: nothing was flown


def refused(table) -> list[tuple[str, list[int]]]:
    """The runs whose scenario was refused (status ``invalid``), by reason, the most common first:
    [(reason, run ids)]. Every controller of such a run was refused for the same reason."""
    status, reason, run = _col(table, "status"), _col(table, "status_reason"), _col(table, "run")
    by: dict[str, set[int]] = {}
    for s, why, r in zip(status, reason, run, strict=True):
        if s == REFUSED:
            by.setdefault(str(why), set()).add(int(r))
    return sorted(((why, sorted(rs)) for why, rs in by.items()), key=lambda item: (-len(item[1]), item[0]))


def _flown(table):
    """The rows of the runs that were flown (a refused run is no flight of any law: it counts in no rate)."""
    import pyarrow.compute as pc

    return table.filter(pc.fill_null(pc.not_equal(table.column("status"), REFUSED), True))


def _refused_lines(gone: list[tuple[str, list[int]]], n_runs: int) -> list[str]:
    n = sum(len(rs) for _, rs in gone)
    out = [f"**Refused:** {n} of {n_runs} runs: their sampled scenario is not allowed (status {REFUSED}), so no law "
           "flew them, and they count in no figure of this report (the dataset's `status_reason` says why, run by "
           "run):\n"]  # fmt: skip
    for why, rs in gone[:5]:
        out.append(f"- {len(rs)} run{'' if len(rs) == 1 else 's'} (run {', '.join(map(str, rs[:5]))}"
                   f"{', ...' if len(rs) > 5 else ''}): {why}")  # fmt: skip
    if len(gone) > 5:
        out.append(f"- and {len(gone) - 5} more reasons")
    return [*out, ""]


def report(out: str | Path) -> Path:
    """Write REPORT.md, summary.json and the figures into the campaign folder ``out``: every figure over the
    runs flown; the runs whose scenario was refused counted apart, with their reasons."""
    out = Path(out)
    everything = read_rows(out)
    gone = refused(everything)
    table = _flown(everything)
    man = json.loads((out / "campaign.json").read_text())
    thr = float(man["recovered_rms"])
    ctrls = man["controllers"]
    n_runs = len(set(_col(everything, "run").tolist()))
    refusals = {"refused": {"runs": sum(len(rs) for _, rs in gone), "reasons": [{"reason": why, "runs": rs} for why, rs in gone]}}
    if table.num_rows == 0:  # nothing was flown: the reasons are the whole report
        write_text(out / "REPORT.md", "\n".join([f"# Campaign {man['name']}\n", *_refused_lines(gone, n_runs)]))
        write_text(out / "summary.json", json.dumps(refusals, indent=2) + "\n")
        return out / "REPORT.md"
    summ = summary(table, thr)
    pair = paired(table, ctrls[0], thr)
    stops = where_it_stops(table, man, thr)
    figs = _figures(out, table, man, thr)
    settle = _settle_text(table)
    sizing = man.get("sizing")
    law = {"airframe": "the practical law sized from the airframe (controller.sizing = \"airframe\")",
           "none": "the law as the base sets it (hand-tuned, not sized from the airframe)"}.get(
        sizing, "the law as the base sets it")  # fmt: skip
    L = [f"# Campaign {man['name']}\n"]
    L.append(f"**Flown:** base `{man['base']}`, {law}; {man['runs']} runs x {len(ctrls)} controllers "
             f"({', '.join(ctrls)}), every controller on the same sampled scenarios; {everything.num_rows} rows.\n")  # fmt: skip
    if gone:
        L += _refused_lines(gone, n_runs)
    L.append(f"**Recovered** (completed, and the RMS of abs(p - p_r) over [onset + {settle}, t_final] below {thr:g} m): "
             + "; ".join(f"{c} {_pct(s['recovery_rate'])} ({s['recovered']} of {s['runs']})" for c, s in summ.items())
             + ".\n")  # fmt: skip
    if pair:
        L.append(f"**Paired** ({ctrls[0]} against each, run by run, on the recovered verdict first: a recovered run "
                 "beats one that did not recover, of two recovered runs the lower settled RMS wins, two that did not "
                 "recover both failed; the win rate is over the decided pairs): " + "; ".join(
                     f"vs {c} {ctrls[0]} wins {p['wins']}, loses {p['losses']}, ties {p['ties']}, both failed "
                     f"{p['both_failed']} (win rate {_pct(p['win_rate'])})" for c, p in pair.items()) + ".\n")  # fmt: skip
    L.append("**Where each law stops:**\n")
    L += [f"- {c}: {text}" for c, text in stops.items()]
    L.append("\n## Per controller\n")
    L.append("| controller | runs | completed | recovered | rate | RMS over (runs) | RMS mean [m] | median [m] | p95 [m] | "
             "CVaR95 [m] | peak p95 [m] | torque p95 [N m] | T/W p95 |")  # fmt: skip
    L.append("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for c, s in summ.items():
        L.append(
            f"| {c} | {s['runs']} | {s['completed']} | {s['recovered']} | {_pct(s['recovery_rate'])} | "
            f"{s['rms_over']} completed | "
            f"{fmt.value(s['rms_mean'])} | {fmt.value(s['rms_median'])} | {fmt.value(s['rms_p95'])} | "
            f"{fmt.value(s['rms_cvar95'])} | {fmt.value(s['peak_p95'])} | {fmt.value(s['torque_max_after_1s_p95'])} | "
            f"{fmt.value(s['thrust_over_weight_p95'])} |"
        )
    L.append(f"\nRMS: the settled RMS of abs(p - p_r) over [onset + {settle}, t_final]; peak: the largest abs(p - p_r) "
             "over [onset, t_final]; torque: the largest abs(tau_n) after 1 s; T/W: the largest thrust over m g. Rate: "
             "recovered over all runs flown (a refused run is none). Every statistic of RMS, peak, torque and T/W is "
             "over the completed runs (recovered or not; the RMS ones over those with a settled window, as many as "
             "'RMS over' says), never over runs that ended early.\n")  # fmt: skip
    grid = man.get("grid", [])
    marg = by_value(table, man, thr) if len(grid) > 2 or not all(_numeric(_col(table, f"param.{k}")) for k in grid) else {}
    if marg:
        L.append("\n## Recovered share by the value of each grid key\n")
        L.append("| key | value | " + " | ".join(ctrls) + " |")
        L.append("|---|---|" + "---|" * len(ctrls))
        for k, vals in marg.items():
            for v, shares in vals.items():
                L.append(f"| {k} | {v} | " + " | ".join(_pct(shares[c]) for c in ctrls) + " |")
        L.append("\nEach share over every grid point and run with that value (the other keys at all their values).\n")
    empty = {c: s["no_window"] for c, s in summ.items() if s["no_window"]}
    if empty:
        L.append(f"**The settled window [onset + {settle}, t_final] was empty or too short** in completed runs ("
                 + ", ".join(f"{c} {n}" for c, n in empty.items()) + "): they have no RMS and none counts as "
                 "recovered; a longer sim.t_final, an earlier onset or a shorter metrics.settle_time gives them one.\n")  # fmt: skip
    L.append("End statuses:\n")
    for c, s in summ.items():
        L.append(f"- {c}: " + ", ".join(f"{k} {v}" for k, v in sorted(s["statuses"].items())))
    if figs:
        L.append("\n## Figures\n")
        for f in figs:
            L.append(f"![{f.stem}]({f.name})")
    path = out / "REPORT.md"
    write_text(path, "\n".join(L) + "\n")
    write_text(out / "summary.json", json.dumps({"summary": summ, "paired": pair, "where_it_stops": stops, **refusals,
                                                 **({"by_value": marg} if marg else {})},
                                                indent=2, default=str) + "\n")  # fmt: skip
    return path


def _share_map(table, c: str, gx, gy, xs, ys, rec) -> np.ndarray:
    ctrl = _col(table, "controller")
    m = np.full((ys.size, xs.size), np.nan)
    for i, x in enumerate(xs):
        for j, y in enumerate(ys):
            sel = (ctrl == c) & (gx == x) & (gy == y)
            if sel.any():
                m[j, i] = rec[sel].mean()
    return m


def _runs(values: list[str], ys, name: str) -> str:
    """``values`` (one per ``ys``) with consecutive equal ones joined: "a for name in [0, 0.5]; b at 0.55"."""
    parts, j = [], 0
    while j < len(values):
        k = j
        while k + 1 < len(values) and values[k + 1] == values[j]:
            k += 1
        span = f"{name} = {fmt.value(ys[j])}" if k == j else f"{name} in [{fmt.value(ys[j])}, {fmt.value(ys[k])}]"
        parts.append(f"{values[j]} for {span}")
        j = k + 1
    return "; ".join(parts) if len(parts) > 1 else f"{values[0]} for every {name}"


def where_it_stops(table, man: dict, thr: float) -> dict[str, str]:
    """Per controller, in words: where its recovered share falls below one half. On a map of two
    grid keys: the grid points below 0.5 and, for each value of the second key, the first value of
    the first key where it falls; on one grid key: the first value; otherwise (random keys): the
    varied key along which recovery falls most, from its lowest fifth to its highest."""
    ctrl = _col(table, "controller")
    rec = _recovered(table, thr)
    grid = man.get("grid", [])
    names = list(dict.fromkeys(ctrl.tolist()))
    out = {}
    if len(grid) == 2 and all(_numeric(_col(table, f"param.{k}")) for k in grid):
        gx, gy = _num(_col(table, f"param.{grid[0]}")), _num(_col(table, f"param.{grid[1]}"))
        xs, ys = np.unique(gx), np.unique(gy)
        for c in names:
            m = _share_map(table, c, gx, gy, xs, ys, rec)
            below = m < 0.5
            if not below.any():
                out[c] = (f"recovered share >= 0.5 at every one of the {m.size} grid points (lowest {fmt.value(np.nanmin(m))}): "
                          f"it does not stop inside {grid[0]} <= {fmt.value(xs.max())}, {grid[1]} <= {fmt.value(ys.max())}")  # fmt: skip
                continue
            if below.all():
                out[c] = (f"recovered share < 0.5 at every one of the {m.size} grid points, already at {grid[0]} = "
                          f"{fmt.value(xs.min())}, {grid[1]} = {fmt.value(ys.min())}")  # fmt: skip
                continue
            firsts = []
            for j in range(ys.size):
                k = np.flatnonzero(below[j])
                firsts.append(f"{grid[0]} = {fmt.value(xs[k[0]])}" if k.size else "nowhere on the grid")
            out[c] = (f"share < 0.5 at {int(below.sum())} of {m.size} grid points; the smallest {grid[0]} where it "
                      f"falls below 0.5: " + _runs(firsts, ys, grid[1]))  # fmt: skip
        return out
    if len(grid) == 1 and _numeric(_col(table, f"param.{grid[0]}")):
        gx = _num(_col(table, f"param.{grid[0]}"))
        xs = np.unique(gx)
        for c in names:
            share = np.array([rec[(ctrl == c) & (gx == x)].mean() for x in xs])
            k = np.flatnonzero(share < 0.5)
            out[c] = (f"share < 0.5 from {grid[0]} = {fmt.value(xs[k[0]])} (share {fmt.value(share[k[0]])})" if k.size
                      else f"share >= 0.5 over the whole grid, {grid[0]} <= {fmt.value(xs.max())}")  # fmt: skip
        return out
    keys = [n[len("param."):] for n in table.column_names if n.startswith("param.")]
    for c in names:
        sel = ctrl == c
        best = None
        for k in keys:
            if not _numeric(_col(table, f"param.{k}")):
                continue  # a key of names (vehicle.layout, ...): REPORT.md's table by value says it
            v = _num(_col(table, f"param.{k}"))[sel]
            if not np.isfinite(v).all() or np.unique(v).size < 5:
                continue
            lo_q, hi_q = np.quantile(v, [0.2, 0.8])
            low, high = rec[sel][v <= lo_q].mean(), rec[sel][v >= hi_q].mean()
            if best is None or low - high > best[1] - best[2]:
                best = (k, low, high, v.min(), lo_q, hi_q, v.max())
        if best is None:
            out[c] = f"recovered {_pct(rec[sel].mean())} of its runs"
            continue
        k, low, high, vmin, lo_q, hi_q, vmax = best
        out[c] = (f"recovery falls most along {k}: {_pct(low)} of the runs in its lowest fifth "
                  f"[{fmt.value(vmin)}, {fmt.value(lo_q)}], {_pct(high)} in its highest [{fmt.value(hi_q)}, {fmt.value(vmax)}]")  # fmt: skip
    return out


def _figures(out: Path, table, man: dict, thr: float) -> list[Path]:
    from ..io.mpl import pyplot

    plt = pyplot()
    paths = [p for p in (_histogram(plt, out, table, thr),) if p is not None]
    grid = man.get("grid", [])
    spans = len(grid) == 2 and all(  # a map needs two values of each key among the runs flown
        _numeric(_col(table, f"param.{k}")) and np.unique(_num(_col(table, f"param.{k}"))).size > 1 for k in grid
    )
    if spans:
        paths += _maps(plt, out, table, man, thr, grid)
    return paths


def _save(plt, fig, path: Path) -> Path:
    from ..base.outputs import atomic_path

    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, bbox_inches="tight", format="png")
    plt.close(fig)
    return path


def _histogram(plt, out: Path, table, thr: float) -> Path | None:
    """The settled RMS of the completed runs with a window, per controller: the runs the table counts."""
    ctrl = _col(table, "controller")
    done = _col(table, "status") == "completed"
    rms = _rms(table)
    counted = done & np.isfinite(rms)
    shown = counted & (rms > 0)
    if not shown.any():
        return None
    fig, ax = plt.subplots(figsize=(7, 4))
    finite = rms[shown]
    bins = np.logspace(np.log10(finite.min()), np.log10(finite.max()) + 1e-9, 40)
    for c in dict.fromkeys(ctrl.tolist()):
        sel = ctrl == c
        ax.hist(rms[sel & shown], bins=bins, histtype="step", lw=1.6,
                label=f"{c}: {int((sel & counted).sum())} completed (drawn), {int((sel & ~done).sum())} did not")  # fmt: skip
    ax.set_xscale("log")
    ax.axvline(thr, color="k", ls="--", lw=1, label=f"recovered below {thr:g} m")
    ax.set_xlabel("settled RMS of |p - p_r| [m] (completed runs)")
    ax.set_ylabel("runs")
    ax.set_title("settled RMS of each completed run, per controller", fontsize=9)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))  # beside the bars, never over them
    return _save(plt, fig, out / "rms_histogram.png")


def _maps(plt, out: Path, table, man: dict, thr: float, grid: list[str]) -> list[Path]:
    """Per controller, the recovered share over the grid with its 0.5 boundary; then every
    controller's boundary on one shared plot, with the law's bounds."""
    from matplotlib.lines import Line2D

    ctrl = _col(table, "controller")
    rec = _recovered(table, thr)
    gx, gy = _num(_col(table, f"param.{grid[0]}")), _num(_col(table, f"param.{grid[1]}"))
    xs, ys = np.unique(gx), np.unique(gy)
    names = list(dict.fromkeys(ctrl.tolist()))
    maps = {c: _share_map(table, c, gx, gy, xs, ys, rec) for c in names}
    cols = min(3, len(names))
    rows = -(-len(names) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.6 * cols, 3.9 * rows), squeeze=False, layout="constrained")
    for ax in axes.flat[len(names):]:
        ax.set_visible(False)
    for ax, c in zip(axes.flat, names, strict=False):
        m = maps[c]
        im = ax.pcolormesh(xs, ys, m, vmin=0, vmax=1, cmap="RdYlGn", shading="nearest")
        handles = []
        if np.nanmin(m) < 0.5 < np.nanmax(m):
            ax.contour(xs, ys, m, levels=[0.5], colors="k", linewidths=1.5)
            handles.append(Line2D([], [], color="k", lw=1.5, label="share 0.5"))
        handles += _bounds(ax, man, grid)
        ax.set_title(f"{c}: recovered share", fontsize=9)
        ax.set_xlabel(grid[0])
        ax.set_ylabel(grid[1])
        if handles:
            ax.legend(handles=handles, fontsize=6, loc="lower left")
    fig.colorbar(im, ax=axes.ravel().tolist(), shrink=0.8, label="recovered share")
    styles = ["-", "--", "-.", ":", (0, (5, 1)), (0, (3, 1, 1, 1))]
    paths = [_save(plt, fig, out / "recovery_map.png")]
    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    handles = []
    for k, c in enumerate(names):
        # each its own colour, dash and width, so that two laws with one boundary both show
        m, color, ls, lw = maps[c], f"C{k}", styles[k % len(styles)], max(3.4 - 0.45 * k, 1.0)
        if np.nanmin(m) < 0.5 < np.nanmax(m):
            ax.contour(xs, ys, m, levels=[0.5], colors=[color], linewidths=lw, linestyles=[ls])
            handles.append(Line2D([], [], color=color, lw=lw, ls=ls, label=f"{c}"))
        else:
            side = "above" if np.nanmin(m) >= 0.5 else "below"
            handles.append(Line2D([], [], color=color, marker="s", ls="none", label=f"{c}: {side} 0.5 everywhere"))
    handles += _bounds(ax, man, grid)
    ax.set_xlim(xs.min(), xs.max())
    ax.set_ylim(ys.min(), ys.max())
    ax.set_xlabel(grid[0])
    ax.set_ylabel(grid[1])
    ax.set_title("the line where each controller's recovered share crosses 0.5", fontsize=9)
    ax.legend(handles=handles, fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    paths.append(_save(plt, fig, out / "recovery_boundaries.png"))
    return paths


def _bounds(ax, man: dict, grid: list[str]) -> list:
    """The law's bounds eps_bar / eps_bar_tau drawn (and returned as legend entries) where the map's
    axes are those losses."""
    from matplotlib.lines import Line2D

    b = man.get("law_bounds", {})
    lines = {"faults.eps": ("eps_bar", b.get("eps_bar")), "faults.eps_tau": ("eps_bar_tau", b.get("eps_bar_tau"))}
    handles = []
    for axis, key in enumerate(grid[:2]):
        name, value = lines.get(key, (None, None))
        if value is None:
            continue
        (ax.axvline if axis == 0 else ax.axhline)(value, color="b", ls=":" if axis == 0 else "-.", lw=1.5)
        handles.append(Line2D([], [], color="b", ls=":" if axis == 0 else "-.", lw=1.5,
                              label=f"law's {name} = {value:g}"))  # fmt: skip
    return handles
