"""Command line: a thin layer over vtolftc's functions.

    vtolftc run SCENARIO [--controller NAME] [--set k=v ...] [--out DIR] [--no-plots]
    vtolftc check SCENARIO [--set k=v ...] [--json]
    vtolftc fdi RUN_DIR [--set fdi.k=v ...] [--json]
    vtolftc reproduce [--out DIR]
    vtolftc compare SCENARIO [--controllers A,B,...] [--set k=v ...] [--out DIR]
    vtolftc export-c SCENARIO [--controller NAME] [--precision float|double] [--set k=v ...] --out DIR

Controller names are those of the registry (``vtolftc.control.registry.CONTROLLERS``; see
``vtolftc run --help``); ``compare`` flies all of them unless told otherwise.
    vtolftc presets | keys | metrics | show SCENARIO

Exit statuses (the same for every command):

    0    the run reached sim.t_final (reproduce: every run ended as the report expects;
         compare: every controller's run reached it)
    1    internal error (a bug: the traceback is printed)
    2    bad input: a key, value, file or output folder that is not allowed; one line, no traceback
    3    a run ended early with a named status (diverged, a limit, the law left its domain);
         check: one of the paper's conditions fails (every condition is still printed)
    130  interrupted by Ctrl-C (SIGINT); 143 by SIGTERM: the data so far is written, status `interrupted`

A warning (legal but almost surely unintended input) is one line on stderr.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import time
import traceback
import warnings
from pathlib import Path

from .base.outputs import folder_name  # noqa: F401 - the command line's folders, named as every writer names them
from .errors import VtolftcError, VtolftcWarning
from .io import fmt

EXIT_OK = 0
EXIT_INTERNAL = 1
EXIT_USAGE = 2
EXIT_ENDED_EARLY = 3
EXIT_CONDITION_FAILS = 3  # vtolftc check: a condition of the paper fails
EXIT_SIGNAL_BASE = 128  # + the signal number: 130 for SIGINT, 143 for SIGTERM


def _controller_help() -> str:
    from .control.registry import CONTROLLERS

    return "; ".join(
        f"{name}{' (default)' if name == 'rftc' else ''}: {c.description}" for name, c in CONTROLLERS.items()
    )


RUNS_HELP = "runs flown at once (default: every core); each the same to the bit as flown alone"
OVERWRITE_HELP = "replace another vtolftc command's outputs in --out (never files vtolftc did not write)"


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("vtolftc")
    except PackageNotFoundError:  # run from a source tree that was not installed
        from . import __version__

        return __version__


def _add_export_parser(sub) -> None:
    ex = sub.add_parser("export-c", help="write a scenario's law as a C99 folder a flight computer builds (make -C DIR)")
    ex.add_argument("scenario", help="preset name or path of a TOML file")
    ex.add_argument("--controller", default=None, help="the controller to export (default: the scenario's "
                    "controller.name); one with a C law: every built-in one")  # fmt: skip
    ex.add_argument("--precision", default="float", help="float (default: what flight computers run) or double")
    ex.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a key, e.g. vehicle.mass=1.2")
    ex.add_argument("--out", required=True, help="the folder to write")
    ex.add_argument("--overwrite", action="store_true", help=OVERWRITE_HELP)


def _parser() -> argparse.ArgumentParser:
    from .control.registry import CONTROLLERS
    from .studies.campaign import shipped

    p = argparse.ArgumentParser(prog="vtolftc", description="Robust fault-tolerant control of VTOL UAVs")
    p.add_argument("--version", action="version", version=f"vtolftc {_version()}")
    sub = p.add_subparsers(dest="command", required=True)

    r = sub.add_parser("run", help="simulate a scenario and write metrics, time series and figures")
    r.add_argument("scenario", help="preset name (see `vtolftc presets`) or path of a TOML file")
    r.add_argument(
        "--controller",
        default=None,
        help="one of: " + _controller_help() + "; or a controller written in Python, module:factory or "
        "'module:factory(key=value, ...)' with literal values (factory(scenario, ...) returns an object with "
        "step(t, state, setpoint); docs/own-controller.md). Default: the scenario's controller.name (rftc, "
        "or the controller a run folder's scenario.toml recorded)",
    )
    r.add_argument("--overwrite", action="store_true", help=OVERWRITE_HELP)
    r.add_argument("--debug", action="store_true", help="print a Python controller's own traceback when it fails")
    r.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE", help="override a key, e.g. faults.onset=20"
    )
    r.add_argument("--out", default=None, help="output folder (default runs/SCENARIO_CONTROLLER)")
    r.add_argument("--no-plots", action="store_true", help="skip the figures")
    r.add_argument("--format", default="csv", help="time series formats, comma-separated: csv (default), mat, parquet")

    pl = sub.add_parser("plot", help="draw a saved run's figures (a --no-plots run, a campaign's kept series, an API save)")
    pl.add_argument("run_dir", help="a run folder (scenario.toml, timeseries.npz, metrics.json)")

    an = sub.add_parser("animate", help="a 3-D animation of a saved run (GIF, or MP4 with the animation extra)")
    an.add_argument("run_dir", help="a folder written by `vtolftc run`")
    an.add_argument("--out", default=None, help="FILE.gif or FILE.mp4 (default RUN_DIR/animation.gif)")

    rr = sub.add_parser("report", help="a one-page REPORT.md for a saved run folder")
    rr.add_argument("run_dir", help="a folder written by `vtolftc run`")

    fd = sub.add_parser("fdi", help="replay the rotor-loss detector [fdi] over a saved run's logged rates and rotor "
                        "commands: which rotors it names, when")  # fmt: skip
    fd.add_argument("run_dir", metavar="RUN_DIR", help="a run folder logged at every control step (sim.log_dt = "
                    "sim.control_dt)")  # fmt: skip
    fd.add_argument("--set", action="append", default=[], metavar="fdi.KEY=VALUE",
                    help="replay with another [fdi] setting, e.g. fdi.loss_threshold=0.9 (repeatable)")  # fmt: skip
    fd.add_argument("--json", action="store_true", help="print the result as JSON")
    _add_export_parser(sub)
    c = sub.add_parser("check", help="evaluate the paper's conditions for a scenario (or another law's own checks)")
    c.add_argument("scenario")
    c.add_argument("--controller", default=None,
                   help="the controller whose conditions to check (default: the scenario's controller.name); "
                   "rftc and baseline: the paper's conditions; another law: its own checks")  # fmt: skip
    c.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    c.add_argument("--json", action="store_true", help="print JSON")

    rp = sub.add_parser("reproduce", help="run Section V: figures 1-5, metrics, check, REPORT.md")
    rp.add_argument("--out", default="reproduce", help="output folder (default ./reproduce)")
    rp.add_argument("--overwrite", action="store_true", help=OVERWRITE_HELP)
    rp.add_argument("--threads", type=int, default=None, help=RUNS_HELP)

    cp = sub.add_parser("compare", help="fly one scenario with several controllers; one table, overlay figures")
    cp.add_argument("scenario")
    cp.add_argument(
        "--controllers",
        default=",".join(CONTROLLERS),
        help=f"comma-separated (default: every registered controller, {','.join(CONTROLLERS)})",
    )
    cp.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    cp.add_argument("--out", default=None, help="output folder (default runs/compare_SCENARIO)")
    cp.add_argument("--overwrite", action="store_true", help=OVERWRITE_HELP)
    cp.add_argument("--no-plots", action="store_true", help="skip the overlay figures")
    cp.add_argument("--threads", type=int, default=None, help=RUNS_HELP)

    _campaign_parser(sub, shipped())

    sub.add_parser("presets", help="list the shipped scenarios")
    sh = sub.add_parser("show", help="print a preset or scenario file as TOML, its bases resolved")
    sh.add_argument("scenario")
    sh.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    sub.add_parser("keys", help="list every settable key with its default")
    sub.add_parser("metrics", help="list every metric with its unit, window and meaning")
    return p


def _campaign_parser(sub, specs: list[str]) -> None:
    """``vtolftc campaign``'s arguments (``specs``: the shipped campaigns' names)."""
    ca = sub.add_parser(
        "campaign",
        help="fly a campaign spec (thousands of sampled faults) into a Parquet dataset; `campaign report DIR`",
    )
    ca.add_argument("spec", help=f"a shipped campaign ({', '.join(specs)}), a TOML spec; or `report DIR`, "
                    "`show NAME` (print a spec's TOML)")  # fmt: skip
    ca.add_argument("dir", nargs="?", default=None, help="with `report`: the campaign folder; with `show`: a spec")
    ca.add_argument("--out", default=None, help="campaign folder (default campaigns/NAME); a rerun resumes it")
    ca.add_argument("--resume", action="store_true", help="fly only what is missing (also what a plain rerun does)")
    ca.add_argument("--threads", type=int, default=None, help="threads of the batch engine (default: every core)")
    ca.add_argument("--engine", choices=("scalar", "lanes"), default="scalar",
                    help="the batch engine: scalar (default), or lanes (16 runs at a time through the vector units; "
                         "the same rows to the bit; its compiled code takes 10-40 min the first time)")  # fmt: skip
    ca.add_argument("--workers", type=int, default=None, help="fly on a Dask LocalCluster of N worker processes")
    ca.add_argument("--scheduler", default=None, help="fly on a running Dask cluster, e.g. tcp://host:8786")
    ca.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="set a key in every run")
    ca.add_argument(
        "--keep-series",
        type=int,
        default=0,
        metavar="K",
        help="runs 0..K-1 also keep their whole series, each a run folder under DIR/series (default 0)",
    )
    ca.add_argument("--no-report", action="store_true", help="skip REPORT.md at the end")


class StopFlag:
    """Ctrl-C (SIGINT) and SIGTERM set a flag that the running simulation reads between segments.

    A second signal while the first is being handled raises KeyboardInterrupt at once (every
    file is written atomically, so nothing torn is left), and so does the first while numba compiles
    (the loop's first compile takes about a minute on a fresh install: nothing has been flown, so nothing
    is lost by not waiting for it). Use as a context manager.
    """

    def __init__(self):
        self.signum: int | None = None
        self._old: dict[int, object] = {}

    def __call__(self) -> bool:
        return self.signum is not None

    def _handle(self, signum, frame):
        if self.signum is not None:
            raise KeyboardInterrupt
        self.signum = signum
        if _compiling(frame):
            raise KeyboardInterrupt

    def __enter__(self) -> StopFlag:
        for s in (signal.SIGINT, signal.SIGTERM):
            try:
                self._old[s] = signal.signal(s, self._handle)
            except ValueError:  # not the main thread: signals stay as they are
                pass
        return self

    def __exit__(self, *exc) -> None:
        for s, old in self._old.items():
            signal.signal(s, old)

    def exit_code(self) -> int:
        return EXIT_SIGNAL_BASE + int(self.signum or signal.SIGINT)


def _at_terminal(stream) -> bool:
    """Whether ``stream`` is a terminal (False for one that cannot say, such as a test's StringIO)."""
    return bool(getattr(stream, "isatty", lambda: False)())


def _compiling(frame) -> bool:
    """Whether ``frame`` is inside numba compiling (or loading) a function for a call."""
    while frame is not None:
        code = frame.f_code
        if code.co_name == "_compile_for_args" and "numba" in code.co_filename:
            return True
        frame = frame.f_back
    return False


_COMPILE_SAID = False


def _kept() -> str:
    """Where compiled code goes, for the notices that say it is being compiled."""
    from ._jit import CACHE_FOLDER

    return f"kept in {CACHE_FOLDER}" if CACHE_FOLDER is not None else "not kept on disk"


class TerminalProgress:
    """Progress of one run on stderr: a line saying the loop is being compiled (once per process,
    when it is not on disk yet, with the seconds so far on a terminal), then, on a terminal and
    for runs longer than ``after`` seconds, the simulated time, its share and, once it means
    something (a second of flying measured, 1 % done), the time left."""

    def __init__(self, label: str, stream=None, after: float = 2.0, compiling: bool | None = None):
        from ._jit import is_compiled

        global _COMPILE_SAID
        self.label = label
        self.stream = stream or sys.stderr
        self.enabled = _at_terminal(self.stream)
        self.after = after
        self.t0 = time.perf_counter()
        self.last = 0.0
        self.shown = False
        self.started: tuple[float, float] | None = None  # (wall, simulated time) when the loop first returned
        self.compiling = (not is_compiled()) if compiling is None else compiling
        self._ticker = None
        if self.compiling and not _COMPILE_SAID:
            _COMPILE_SAID = True
            print(f"vtolftc: compiling the simulation loop for this version (once; about a minute; {_kept()})",
                  file=self.stream)  # fmt: skip
            if self.enabled:
                self._start_ticker()

    def _start_ticker(self) -> None:
        import threading

        stop = threading.Event()

        def tick():
            while not stop.wait(1.0):
                self.stream.write(f"\rcompiling: {time.perf_counter() - self.t0:.0f} s   ")
                self.stream.flush()
                self.shown = True

        thread = threading.Thread(target=tick, daemon=True)
        thread.start()
        self._ticker = (stop, thread)

    def _stop_ticker(self) -> None:
        if self._ticker is not None:
            stop, thread = self._ticker
            stop.set()
            thread.join()
            self._ticker = None

    def __call__(self, t: float, t_final: float) -> None:
        now = time.perf_counter()
        if self.started is None:  # the loop's first return: compiled or loaded
            self._stop_ticker()
            self.started = (now, t)
        el = now - self.t0
        if not self.enabled or el < self.after or now - self.last < 0.2:
            return
        self.last = now
        frac = t / t_final if t_final > 0 else 1.0
        flown, wall = t - self.started[1], now - self.started[0]
        line = f"\r{self.label}: t = {t:.1f} / {t_final:g} s ({100 * frac:.0f} %)"
        if wall >= 1.0 and flown > 0 and frac >= 0.01:
            line += f", {wall * (t_final - t) / flown:.0f} s left"
        self.stream.write(line + "   ")
        self.stream.flush()
        self.shown = True

    def done(self) -> None:
        self._stop_ticker()
        if self.shown:
            self.stream.write("\r\033[K")
            self.stream.flush()


def cmd_run(args, stop: StopFlag) -> int:
    from .base.outputs import OutputFolder, writer
    from .control import python_spec
    from .errors import ConfigError
    from .io import plots
    from .scenario.config import load_scenario
    from .sim.result import EXPORT_FORMATS
    from .sim.run import simulate

    formats = tuple(f.strip() for f in args.format.split(",") if f.strip())
    for f in formats or ("",):
        if f not in EXPORT_FORMATS:
            raise ConfigError("--format", f, "one or more of " + ", ".join(EXPORT_FORMATS) + ", comma-separated")
    from .sim.callback import is_import_path, load_controller

    scn = load_scenario(args.scenario, args.set)
    name = args.controller or scn.controller.name  # a run folder's scenario.toml names the controller that flew
    spec = None
    if is_import_path(name):  # a controller written in Python, made for this scenario
        controller = load_controller(name, scn)
        name = spec = python_spec.parse(name).text
    else:
        scn.with_controller(name)  # an unknown controller is refused before the folder is touched
        controller = name
    args.controller = name
    out = Path(args.out) if args.out else Path("runs") / f"{folder_name(scn.name)}_{folder_name(name)}"
    identity = writer("run", scn.name, [name])
    with OutputFolder(out, "--out" if args.out else "output folder", identity=identity, overwrite=args.overwrite):
        progress = TerminalProgress(f"{scn.name} with {name}")
        try:
            result = simulate(scn, controller=controller, stop=stop, progress=progress, controller_spec=spec)
        finally:
            progress.done()
        interrupted = result.status.label == "interrupted"
        plotted = not args.no_plots and not interrupted  # a stopped run is written at once, without figures
        if plotted:
            plots.run_figures(result, out)
        result.save(out, formats)  # metrics.json last
    _say_controller_error(result, args, out)
    m = result.metrics()
    first = "compiling the loop, once" if progress.compiling else "loading the compiled loop"
    print(
        f"{scn.name} with {name}: {m['status']} at t = {m['t_end']:.4g} s ({result.status.reason}); "
        f"{m['steps']:,} steps in {m['wall_time_s']:.2f} s"
        + (f" (+ {m['compile_time_s']:.1f} s {first})" if m["compile_time_s"] > 0.5 else "")
    )
    about = result.metrics_about(m)
    undefined = result.undefined_metrics()
    for k in RUN_SHOWN:
        if k in m and k not in undefined:
            where = about[k]["window_s"]
            span = f"  over [{where[0]:.4g}, {where[1]:.4g}] s" if where is not None and where[0] != where[1] else ""
            print(f"  {k:<34} {fmt.value(m[k], about[k]['unit'])}{span}")
    print(
        f"wrote {out}/metrics.json, scenario.toml, timeseries.npz, "
        + ", ".join(f"timeseries.{f}" for f in formats)
        + (", figures" if plotted else " (no figures: interrupted)" if interrupted and not args.no_plots else "")
    )
    return _status_code(result.status, stop)


RUN_SHOWN = (
    "recovered",
    "pos_err_final",
    "yaw_err_final",
    "pos_err_rms_settled",
    "pos_err_peak_after_fault",
    "thrust_max",
    "torque_max_abs_after_1s",
    "torque_reversals_per_s",
    "u_cz_min",
    "theta_abs_max",
    "rotor_saturation_fraction",
    "rotor_utilisation_max_after_fault",
    "unallocated_max_abs_after_fault",
)


def _say_controller_error(result, args, out: Path) -> None:
    """A Python controller's mistake in one line (its traceback with --debug, and in the run folder)."""
    if result.controller_error is None:
        return
    where = f"; its traceback: {out / 'controller_error.txt'}" if result.controller_traceback else ""
    print(f"vtolftc: error: controller {args.controller}: {result.controller_error}{where}", file=sys.stderr)
    if getattr(args, "debug", False) and result.controller_traceback:
        print(result.controller_traceback, file=sys.stderr, end="")


def _status_code(status, stop: StopFlag) -> int:
    from .sim.result import ExitStatus

    if status is ExitStatus.INTERRUPTED:
        return stop.exit_code()
    return EXIT_OK if status.ok else EXIT_ENDED_EARLY


def _say_if_compiling_the_step() -> None:
    """At a terminal, one line before ``check`` compiles the controllers' step (``Controller.step``, which the
    conditions step at t = 0): on a fresh install that takes about a minute, and without it ``check`` is
    silent all that time. Not when stderr is not a terminal: scripts and tests read stderr."""
    from ._jit import is_compiled

    if not is_compiled("sim.stepping._controller_step") and _at_terminal(sys.stderr):
        print(f"vtolftc: compiling the controllers' step for this version (once; about a minute on two cores; {_kept()})",
              file=sys.stderr)  # fmt: skip


def cmd_check(args, stop: StopFlag) -> int:
    from .scenario.config import load_scenario
    from .studies import conditions, controllability, rotor_loss

    scn = load_scenario(args.scenario, args.set)
    name = args.controller or scn.controller.name
    _say_if_compiling_the_step()
    table = controllability.of_scenario(scn)  # the airframe's, whatever the law (None without rotor limits)
    ctl = {"controllability": [c.as_dict() for c in table]} if table is not None else {}
    own_loss = controllability.scenario_loss(scn, table) if table is not None else None
    if own_loss is not None:
        ctl["scenario_loss"] = own_loss.as_dict()
    if not args.json and table is not None:
        print("\n".join(controllability.lines(scn, table)) + "\n")
    hovers = rotor_loss.of_scenario(scn)  # a quadrotor's relaxed hovers (None for other airframes)
    if hovers is not None:
        ctl["relaxed_hover"] = [dict(h.as_dict(), tw_spin_up=su) for h, su in zip(*hovers[:2], strict=True)]
        ctl["two_opposite_lost"] = [p.as_dict() for p in hovers[2]]
        if not args.json:
            print("\n".join(rotor_loss.lines(scn, hovers)) + "\n")
    own = _law_checks(scn, name)
    if own is not None:  # a law that is not the paper's: its own checks, in words
        if args.json:
            doc = {"scenario": scn.name, "controller": name, "conditions": [], "law_checks": own, **ctl}
            print(json.dumps(doc, indent=2))
        else:
            print(f"{scn.name} with {name}: {own}")
        return EXIT_OK
    scn = scn.with_controller(name)
    conds = conditions.evaluate(scn)
    sized = [{"key": f"controller.{k}", "value": v, "rule": why} for k, v, why in scn.sized]
    if args.json:
        doc = {"scenario": scn.name, "controller": name, "conditions": conditions.as_dicts(conds), **ctl}
        if sized:
            doc["sized_from_airframe"] = sized
        print(json.dumps(doc, indent=2))
    else:
        if sized:
            print(f"the law sized from the airframe for {scn.name} (controller.sizing = 'airframe'; a key set wins):")
            for d in sized:
                v = d["value"]
                shown = "[" + ", ".join(f"{x:.4g}" for x in v) + "]" if isinstance(v, tuple) else f"{v:.4g}"
                print(f"  {d['key']:<32} = {shown:<28} {d['rule']}")
            print()
        print(f"conditions of the paper for {scn.name} with {name}:")
        for c in conds:
            print(c.line())
        broken = [c.name for c in conds if c.holds is False]
        print(f"\n{len(broken)} of {len(conds)} conditions fail" + (": " + ", ".join(broken) if broken else ""))
    return EXIT_CONDITION_FAILS if any(c.holds is False for c in conds) else EXIT_OK


def _law_checks(scn, name: str) -> str | None:
    """What ``vtolftc check --controller NAME`` says of a law that is not the paper's (None for rftc and
    its variants, whose conditions are the paper's): the law's own cross-key checks, which every
    scenario passes when it loads, or that a Python controller is not checked."""
    from .control.python_spec import names_python
    from .control.registry import law, spec

    if names_python(name):
        return ("a controller written in Python: vtolftc checks nothing of it beyond what it returns in flight; "
                "the paper's conditions are those of rftc (vtolftc check SCENARIO --controller rftc)")  # fmt: skip
    spec(name)  # an unknown name: one line, exit 2
    lw = law(name)
    if lw.name == "rftc":
        return None
    checks = (f"its own checks across its keys (Law.check of control/{lw.name}.py) hold" if lw.check is not None
              else "it declares no conditions of its own")  # fmt: skip
    return (f"{checks}; the paper's conditions (Assumptions 1-2, (24), (25), (29), the attitude loop's period) are "
            f"those of the paper's law, rftc (vtolftc check SCENARIO --controller rftc)")


class CampaignProgress:
    """Runs done / total, runs/s, ETA and failures so far, on one terminal line (silent elsewhere)."""

    def __init__(self, stream=None):
        self.stream = stream or sys.stderr
        self.enabled = _at_terminal(self.stream)
        self.failures = 0
        self.shown = False

    def __call__(self, done: int, total: int, failed: int, elapsed: float) -> None:
        self.failures += failed
        if not self.enabled:
            return
        rate = done / elapsed if elapsed > 0 else float("nan")
        eta = (total - done) / rate if rate > 0 else float("nan")
        self.stream.write(f"\rcampaign: {done} / {total} runs, {rate:.1f} runs/s, ETA {eta:.0f} s, "
                          f"{self.failures} rows not completed   ")  # fmt: skip
        self.stream.flush()
        self.shown = True

    def done(self) -> None:
        if self.shown:
            self.stream.write("\n")


def cmd_campaign(args, stop: StopFlag) -> int:
    from .errors import ConfigError
    from .studies.campaign import check_keep_series, load_spec, read_rows, run_campaign, shipped
    from .studies.campaign_report import refused, report

    if args.spec == "report":
        if args.dir is None:
            from .errors import UsageError

            raise UsageError("campaign report needs the campaign folder: vtolftc campaign report DIR")
        print(f"wrote {report(args.dir)}")
        return EXIT_OK
    if args.spec == "show":
        from .studies.campaign import spec_text

        if args.dir is None:
            from .errors import UsageError

            raise UsageError(f"campaign show needs a spec: vtolftc campaign show NAME ({', '.join(shipped())})")
        print(spec_text(args.dir), end="")
        return EXIT_OK
    if args.dir is not None:
        raise ConfigError("campaign", args.dir, "one spec (the folder goes in --out)")
    _threads(args)
    check_keep_series(args.keep_series)  # before a Dask cluster starts or the folder is touched
    spec = load_spec(args.spec, args.set)
    try:
        for line in spec.scenario(0).warnings():  # what is legal but almost surely not meant, on run 0
            print(f"vtolftc: warning: run 0: {line}", file=sys.stderr)
    except ConfigError:
        pass  # a run whose sampled values are not allowed is stored as invalid, with its reason
    out = Path(args.out) if args.out else Path("campaigns") / folder_name(spec.name)
    if args.workers is not None and args.workers < 1:
        raise ConfigError("--workers", args.workers, "a whole number >= 1")
    client = None
    if args.workers is not None or args.scheduler is not None:
        from .studies.campaign import dask_client

        client = dask_client(args.scheduler, args.workers)
    prog = CampaignProgress()
    where = "here" if client is None else f"on Dask ({args.scheduler or f'{args.workers} local workers'})"
    where += f", the {args.engine} engine" if args.engine != "scalar" else ""
    print(f"campaign {spec.name}: {spec.total} runs x {len(spec.controllers)} controllers into {out}, {where}")
    try:
        outcome = run_campaign(
            spec, out, threads=args.threads, stop=stop, progress=prog, client=client, keep_series=args.keep_series,
            engine=args.engine,
        )
    finally:
        if client is not None:
            client.close()
    prog.done()
    for note in outcome.notes:
        print(f"vtolftc: note: {note}", file=sys.stderr)
    print(f"{outcome.flown_chunks} chunks flown, {outcome.kept_chunks} kept from before, {outcome.wall_s:.1f} s")
    if args.keep_series:
        print(f"whole series of runs 0..{min(args.keep_series, spec.total) - 1}: {out / 'series'} (run folders)")
    if outcome.interrupted:
        print("interrupted: the finished chunks are stored; run the same command again to resume")
        return stop.exit_code()
    gone = refused(read_rows(out))
    if gone:
        n = sum(len(runs) for _, runs in gone)
        print(f"vtolftc: warning: {n} of {spec.total} runs were refused, so no law flew them (status invalid; REPORT.md "
              f"lists the reasons), e.g. run {gone[0][1][0]}: {gone[0][0]}", file=sys.stderr)  # fmt: skip
    if not args.no_report:
        print(f"wrote {report(out)}")
    return EXIT_OK


def cmd_animate(args, stop: StopFlag) -> int:
    from .io.animate import animate

    tty = sys.stderr.isatty()

    def progress(i: int, n: int) -> None:
        if tty:
            sys.stderr.write(f"\ranimate: frame {i + 1} / {n}   ")
            sys.stderr.flush()

    try:
        path = animate(args.run_dir, args.out, progress=progress)
    finally:
        if tty:
            sys.stderr.write("\r\033[K")
    print(f"wrote {path}")
    return EXIT_OK


def cmd_fdi(args, stop: StopFlag) -> int:
    from .studies.fdi_replay import replay

    r = replay(args.run_dir, args.set)
    print(json.dumps(r.as_dict(), indent=2) if args.json else "\n".join(r.lines()))
    return EXIT_OK


def cmd_export_c(args, stop: StopFlag) -> int:
    from .base.outputs import OutputFolder, writer
    from .errors import ConfigError
    from .flight.export import PRECISIONS, clean_build, export_c
    from .scenario.config import load_scenario

    if args.precision not in PRECISIONS:
        raise ConfigError("--precision", args.precision, "one of 'float', 'double'")
    scn = load_scenario(args.scenario, args.set)
    name = args.controller or scn.controller.name
    scn.with_controller(name)  # an unknown controller is refused before the folder is touched
    clean_build(Path(args.out))  # an exported folder built since: its build products go with the old export
    with OutputFolder(Path(args.out), "--out", identity=writer("export-c", scn.name, [name]), overwrite=args.overwrite):
        m = export_c(scn, name, args.precision, Path(args.out))
    print(f"{m['scenario']} with {m['controller']} ({m['law']}, {m['precision']}, {m['n_rotors']} rotors) "
          f"written to {args.out}: build it with `make -C {args.out}`")  # fmt: skip
    return EXIT_OK


def cmd_plot(args, stop: StopFlag) -> int:
    from .base.outputs import OutputFolder
    from .io import plots
    from .sim.result import SimulationResult

    result = SimulationResult.load(args.run_dir)
    with OutputFolder(args.run_dir, "RUN_DIR", clean=False):  # the figures join the folder's outputs
        paths = plots.run_figures(result, Path(args.run_dir))
    print(f"wrote {len(paths)} figures into {args.run_dir}: " + ", ".join(p.name for p in paths))
    return EXIT_OK


def cmd_report(args, stop: StopFlag) -> int:
    from .studies.run_report import report

    print(f"wrote {report(args.run_dir)}")
    return EXIT_OK


def _threads(args) -> int | None:
    """``--threads``, checked: None (every core) or a whole number >= 1."""
    from .errors import ConfigError

    if args.threads is not None and args.threads < 1:
        raise ConfigError("--threads", args.threads, "a whole number >= 1")
    return args.threads


def cmd_reproduce(args, stop: StopFlag) -> int:
    from .studies.reproduce import reproduce

    outcome = reproduce(args.out, stop=stop, progress_factory=TerminalProgress, overwrite=args.overwrite,
                        threads=_threads(args))  # fmt: skip
    if outcome.interrupted:
        return stop.exit_code()
    return EXIT_OK if not outcome.unexpected else EXIT_ENDED_EARLY


def cmd_compare(args, stop: StopFlag) -> int:
    from .scenario.config import load_scenario
    from .studies.compare import compare

    threads = _threads(args)
    scn = load_scenario(args.scenario, args.set)
    from .control.python_spec import split_names

    names = split_names(args.controllers)
    out = Path(args.out) if args.out else Path("runs") / f"compare_{folder_name(scn.name)}"
    outcome = compare(scn, names, out, stop=stop, progress_factory=TerminalProgress, overwrite=args.overwrite,
                      plots=not args.no_plots, threads=threads)  # fmt: skip
    print(outcome.table, end="")
    if outcome.interrupted:
        return stop.exit_code()
    print(f"wrote {out}/COMPARE.md, " + ("" if args.no_plots else "figures and ") + "each run's folder")
    return EXIT_OK if all(r.status.ok for r in outcome.runs.values()) else EXIT_ENDED_EARLY


def cmd_presets(args, stop: StopFlag) -> int:
    from .scenario.config import load_scenario, preset_names

    for name in preset_names():
        print(f"{name:<18} {load_scenario(name).description}")
    return EXIT_OK


KEYS_HEADER = """\
# Every settable key: its default, its meaning and what it allows. A scenario file starts from a preset
# (base = "practical-a") and sets what differs; a default is what a key takes when neither the file nor
# its base sets it. The defaults alone are not a flight: [controller] and [sim] default to the paper's
# literal law at a 1e-4 s step, which leaves its domain within a minute of hovering, so a file without
# base must set both (as a run folder's scenario.toml does)."""


def cmd_show(args, stop: StopFlag) -> int:
    from .scenario.config import base_chain, load_scenario, to_toml

    scn = load_scenario(args.scenario, args.set)
    chain = " <- ".join(base_chain(args.scenario))
    print(f"# {args.scenario} as flown: every key, the chain of bases resolved ({chain})"
          + ("; values sized from the airframe included" if scn.sized else ""))  # fmt: skip
    print(to_toml(scn), end="")
    return EXIT_OK


def cmd_metrics(args, stop: StopFlag) -> int:
    from .sim.metric_defs import table

    print("# Every metric of a run (metrics.json; `about` there gives each window in seconds).")
    print(table(), end="")
    return EXIT_OK


def cmd_keys(args, stop: StopFlag) -> int:
    from dataclasses import fields

    from .scenario.config import SECTIONS, Scenario

    defaults = Scenario().to_dict()
    print(KEYS_HEADER)
    for sec, cls in SECTIONS.items():
        for f in fields(cls):
            spec = f.metadata["spec"]
            allowed = spec.allowed()
            doc = spec.doc + (f"; {allowed}" if allowed else "")
            print(f"{sec}.{f.name} = {json.dumps(defaults[sec][f.name])}" + (f"    # {doc}" if doc else ""))
            if sec == "faults" and f.name == "rotor_onset":
                from .scenario.config import ROTOR_INDEX, ROTOR_INDEX_DOC

                print(f"{ROTOR_INDEX} = 0    # {ROTOR_INDEX_DOC}")
    return EXIT_OK


def _one_line_warning(message, category, filename, lineno, file=None, line=None):
    if issubclass(category, VtolftcWarning):
        print(f"vtolftc: warning: {message}", file=sys.stderr)
    else:  # another package's warning: one line too, naming where it came from
        first = str(message).strip().splitlines()[0] if str(message).strip() else category.__name__
        print(f"vtolftc: warning: {category.__name__} from {Path(filename).name}: {first}", file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    handler = {
        "run": cmd_run,
        "check": cmd_check,
        "reproduce": cmd_reproduce,
        "compare": cmd_compare,
        "campaign": cmd_campaign,
        "report": cmd_report,
        "animate": cmd_animate,
        "plot": cmd_plot,
        "fdi": cmd_fdi,
        "export-c": cmd_export_c,
        "presets": cmd_presets,
        "show": cmd_show,
        "keys": cmd_keys,
        "metrics": cmd_metrics,
    }[args.command]
    with warnings.catch_warnings():
        warnings.simplefilter("default", VtolftcWarning)  # each distinct warning once, whatever filters say
        # a numerical problem inside a run ends it with a named status: NumPy's own warnings add nothing
        warnings.simplefilter("ignore", RuntimeWarning)
        warnings.showwarning = _one_line_warning
        return _run_handler(handler, args)


def _run_handler(handler, args) -> int:
    stop = StopFlag()
    try:
        from ._jit import notice_if_uncached

        notice_if_uncached()
        with stop:
            return handler(args, stop)
    except VtolftcError as exc:
        print(f"vtolftc: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        newline = "\n" if _at_terminal(sys.stderr) else ""  # after the ^C or a progress line
        print(newline + "vtolftc: interrupted", file=sys.stderr)
        return stop.exit_code()
    except BrokenPipeError:  # the reader of our output went away (`vtolftc keys | head`): nothing to say
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OK
    except OSError as exc:  # a write the folder checks could not foresee (a full disk, ...)
        print(f"vtolftc: error: cannot write: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except Exception:
        traceback.print_exc()
        print("vtolftc: internal error (a bug in vtolftc; the traceback above says where)", file=sys.stderr)
        return EXIT_INTERNAL


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
