"""The runner: ``simulate`` packs a Scenario (``vtolftc.sim.packing``), flies it through the compiled
loop (``vtolftc.sim.loop``) in segments and returns the whole record (``vtolftc.sim.result``).

The names of the packing, the loop and a few laws' helpers that were importable from here still are,
each with a DeprecationWarning naming its module (``REEXPORTED``); a later version removes them.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from .._jit import notice_if_uncached
from ..base import records as L
from ..control import python_spec
from ..errors import ConfigError, ConfigTypeError
from ..model.dynamics import stage_time
from ..scenario.config import Scenario, as_scenario, log_rows
from .loop import UserDisturbanceLoop, init_loop, run_loop
from .packing import initial_state, pack_run
from .result import SimulationResult
from .segments import fly_in_segments

SEGMENT_SECONDS = 0.05  # wall time a loop segment aims at: a stop request is seen within about this


def simulate(
    scenario: Scenario | str | Path,
    controller=None,
    disturbance_fn=None,
    *,
    stop: Callable[[], bool] | None = None,
    progress: Callable[[float, float], None] | None = None,
    segment_steps: int | None = None,
    controller_spec: str | None = None,
) -> SimulationResult:
    """Fly ``scenario`` with the named controller and return the whole record.

    The compiled loop runs in segments of about ``SEGMENT_SECONDS`` of wall time and returns to
    Python between them, with its whole state kept: the result is bit for bit that of one call.

    Args:
        scenario: a Scenario (``vtolftc.load_scenario``), or a preset name or TOML path.
        controller: None (the default): the scenario's own ``controller.name`` (``"rftc"`` unless it
            says otherwise); a name of the registry (``vtolftc.control.registry.CONTROLLERS``):
            ``"rftc"`` (the paper's law), ``"baseline"`` (without its fault-tolerant terms), ...;
            or a controller written in Python: its text ``"module:factory(key=value, ...)"``, or
            any object with ``step(t, state, setpoint) -> Command`` (``vtolftc.sim.callback``,
            docs/own-controller.md). The run's scenario records it in ``controller.name``.
        disturbance_fn: optional extra disturbance ``fn(t, x, out)`` writing
            ``out[0:3] = d_f`` (earth frame, N) and ``out[3:6] = d_tau`` (body frame, N m) for
            time ``t`` and plant state ``x`` (13,); ``out`` is zero before each call. It is
            compiled with numba (nopython) and added at every RK4 stage to the scenario's own
            disturbance; the simulator's compiled loop calls it, so a new function costs only its own
            compile. A function that raises ends the run: ConfigError with the time.
        stop: called between segments; when it returns True the run ends there with status
            ``INTERRUPTED`` and the data so far (the command line passes its Ctrl-C/SIGTERM flag).
        progress: called between segments with (t, t_final) [s].
        segment_steps: integration steps per segment; None adapts it to ``SEGMENT_SECONDS``.
        controller_spec: with a Python controller object, the text that makes it
            (``module:factory(...)``), recorded so that the run's folder can fly it again; without
            it the run records ``<python NAME>``, which does not fly again by itself.

    Raises:
        ConfigError / ConfigTypeError: a scenario, controller or function that is not allowed.
    """
    notice_if_uncached()
    scenario = as_scenario(scenario)
    if controller is None:
        controller = scenario.controller.name
    if python_spec.names_python(controller):  # a Python controller's text
        from .callback import load_controller

        text, controller = controller, load_controller(controller, scenario)  # a recorded <python NAME> raises
        controller_spec = python_spec.parse(text).text
    if not isinstance(controller, str):  # a controller written in Python (the protocol of sim.callback)
        from .callback import fly

        if disturbance_fn is not None or segment_steps is not None:
            raise ConfigTypeError("controller", controller, "a controller name when disturbance_fn or segment_steps is given")
        return fly(scenario, controller, stop=stop, progress=progress, spec=controller_spec)
    flown = scenario.with_controller(controller)  # raises ConfigError for an unknown name
    if segment_steps is not None and (
        isinstance(segment_steps, bool) or not isinstance(segment_steps, int) or segment_steps < 1
    ):
        raise ConfigTypeError("segment_steps", segment_steps, "a whole number of steps >= 1, or None")
    loop = run_loop if disturbance_fn is None else UserDisturbanceLoop(disturbance_fn)
    run = pack_run(flown, controller)
    n_steps = run.n_steps
    log = np.zeros((log_rows(flown.sim), L.N_LOG))
    stats = np.zeros(L.N_STAT)
    lp = np.zeros(L.N_LOOP)
    init_loop(lp, stats, run.ref)
    args = run.loop_args(log, stats, lp)

    code = [L.EXIT_RUNNING]

    def advance(seg: int) -> None:
        k_stop = min(int(lp[L.LOOP_K]) + seg, n_steps + 1)
        code[0] = loop(*args, k_stop)

    def interrupt() -> None:
        lp[L.LOOP_STATUS] = L.EXIT_INTERRUPTED

    def tick() -> None:
        if progress is not None:
            progress(stage_time(int(lp[L.LOOP_K]), flown.sim.dt, 0), flown.sim.t_final)

    wall, compile_s = fly_in_segments(
        advance, lambda: code[0] == L.EXIT_RUNNING, interrupt, seconds=SEGMENT_SECONDS,
        segment_steps=segment_steps, stop=stop, after=tick,
    )  # fmt: skip
    if disturbance_fn is not None and (t_raised := loop.raised_at()) is not None:
        raise ConfigError("disturbance_fn", disturbance_fn, f"a function that returns: it raised at t = {t_raised:.6g} s "
                          "(numba's compiled code does not keep what it raised: run it at that t and state in Python)")  # fmt: skip
    return SimulationResult.from_loop(
        flown, controller, code[0], log[: int(lp[L.LOOP_N_LOG])].copy(), stats.copy(), lp, run.stage_kind,
        wall, compile_s,
    )  # fmt: skip


def control_steps(scenario: Scenario, times, states, controller: str | None = None) -> np.ndarray:
    """The law stepped at each of ``times`` on the given plant states, its memory kept between steps.

    ``states`` (n, N_X), ``times`` (n,) [s], spaced by ``sim.control_dt`` as the law's estimators
    assume. The reference is the scenario's. Returns the controller outputs (n, N_COUT), layout
    ``records.CO_*``. The first step starts from fresh controller state (zero command derivatives).
    The steps are ``vtolftc.Controller.step``'s: one stepping path.
    """
    from .stepping import Controller

    ctrl = Controller(scenario, controller or scenario.controller.name)
    states = np.atleast_2d(np.asarray(states, dtype=np.float64))
    return np.array([ctrl.step(float(t), states[i]).diagnostics for i, t in enumerate(np.asarray(times, dtype=float))])


def control_at(scenario: Scenario, t: float = 0.0, x=None, controller: str | None = None) -> np.ndarray:
    """One control step from the scenario's initial state (or ``x``) at time ``t``.

    Returns the controller output (N_COUT,), record ``records.CO_*``: what (20)-(28) command
    for that state with fresh controller state (zero command derivatives).
    """
    state = initial_state(scenario.initial) if x is None else np.array(x, dtype=np.float64)
    return control_steps(scenario, [t], [state], controller)[0]


# names importable from here before they had modules of their own: name -> module under vtolftc
REEXPORTED = {
    "derivative_filter": "control.common",
    "pack_controller": "control.registry",
    "effective_k_a": "control.rftc",
    "init_stats": "sim.loop",
    "pitch_of_quat": "sim.loop",
    "PackedRun": "sim.packing",
    "build_bank": "sim.packing",
    "pack_model": "sim.packing",
    "pack_reference": "sim.packing",
    "pack_rotor_faults": "sim.packing",
    "pack_sim": "sim.packing",
    "pack_vehicle": "sim.packing",
    "rotor_stage_kind": "sim.packing",
    "ExitStatus": "sim.result",
}


def __getattr__(name: str):
    if name in REEXPORTED:
        import importlib
        import warnings

        where = f"vtolftc.{REEXPORTED[name]}"
        warnings.warn(f"vtolftc.sim.run.{name} is {where}.{name}: import it from there (this name goes in a later "
                      "version)", DeprecationWarning, stacklevel=2)  # fmt: skip
        return getattr(importlib.import_module(where), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
