"""Command line: a thin layer over vtolftc's functions.

    vtolftc run SCENARIO [--controller rftc|baseline] [--set k=v ...] [--out DIR] [--no-plots]
    vtolftc check SCENARIO [--set k=v ...] [--json]
    vtolftc reproduce [--out DIR]
    vtolftc presets | keys

A user mistake (bad key, value, file) prints one line naming it and exits with status 2.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from .errors import VtolftcError

EXIT_USAGE = 2


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="vtolftc", description="Robust fault-tolerant control of VTOL UAVs")
    sub = p.add_subparsers(dest="command", required=True)

    r = sub.add_parser("run", help="simulate a scenario and write metrics, time series and figures")
    r.add_argument("scenario", help="preset name (see `vtolftc presets`) or path of a TOML file")
    r.add_argument("--controller", default="rftc", help="rftc (default) or baseline")
    r.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE", help="override a key, e.g. faults.onset=20"
    )
    r.add_argument("--out", default=None, help="output folder (default runs/SCENARIO_CONTROLLER)")
    r.add_argument("--no-plots", action="store_true", help="skip the figures")

    c = sub.add_parser("check", help="evaluate the paper's conditions for a scenario")
    c.add_argument("scenario")
    c.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    c.add_argument("--json", action="store_true", help="print JSON")

    rp = sub.add_parser("reproduce", help="run Section V: figures 1-5, metrics, check, REPORT.md")
    rp.add_argument("--out", default="reproduce", help="output folder (default ./reproduce)")

    sub.add_parser("presets", help="list the shipped scenarios")
    sub.add_parser("keys", help="list every settable key with its default")
    return p


def cmd_run(args) -> int:
    from . import plots
    from .config import load_scenario
    from .simulate import simulate

    scn = load_scenario(args.scenario, args.set)
    result = simulate(scn, controller=args.controller)
    out = Path(args.out or f"runs/{scn.name}_{args.controller}")
    result.save(out)
    if not args.no_plots:
        plots.run_figures(result, out)
    m = result.metrics()
    print(
        f"{scn.name} with {args.controller}: {m['status']} at t = {m['t_end']:.4g} s ({result.status.reason}); "
        f"{m['steps']:,} steps in {m['wall_time_s']:.2f} s"
    )
    for k in (
        "pos_err_final",
        "yaw_err_final",
        "pos_err_rms_after_fault",
        "pos_err_peak_after_fault",
        "thrust_max",
        "torque_max_abs_after_1s",
        "torque_reversals_per_s",
        "u_cz_min",
        "theta_abs_max",
        "rotor_saturation_fraction",
        "rotor_utilisation_max_after_fault",
        "unallocated_max_abs",
    ):
        if k in m:
            print(f"  {k:<34} {m[k]}")
    print(f"wrote {out}/metrics.json, timeseries.npz, timeseries.csv" + ("" if args.no_plots else ", figures"))
    return 0


def cmd_check(args) -> int:
    from . import conditions
    from .config import load_scenario

    scn = load_scenario(args.scenario, args.set)
    conds = conditions.evaluate(scn)
    if args.json:
        print(json.dumps({"scenario": scn.name, "conditions": conditions.as_dicts(conds)}, indent=2))
    else:
        print(f"conditions of the paper for {scn.name}:")
        for c in conds:
            print(c.line())
        broken = [c.name for c in conds if c.holds is False]
        print(f"\n{len(broken)} of {len(conds)} conditions fail" + (": " + ", ".join(broken) if broken else ""))
    return 0


def cmd_reproduce(args) -> int:
    from .report import reproduce

    reproduce(args.out)
    return 0


def cmd_presets(args) -> int:
    from .config import load_scenario, preset_names

    for name in preset_names():
        print(f"{name:<18} {load_scenario(name).description}")
    return 0


def cmd_keys(args) -> int:
    from .config import Scenario

    for sec, values in Scenario().to_dict().items():
        if isinstance(values, dict):
            for k, v in values.items():
                print(f"{sec}.{k} = {json.dumps(v)}")
    return 0


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    handler = {
        "run": cmd_run,
        "check": cmd_check,
        "reproduce": cmd_reproduce,
        "presets": cmd_presets,
        "keys": cmd_keys,
    }[args.command]
    try:
        return handler(args)
    except VtolftcError as exc:
        print(f"vtolftc: error: {exc}", file=sys.stderr)
        return EXIT_USAGE


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
