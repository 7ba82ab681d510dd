"""A controller written in Python, flown by the compiled simulator: ``simulate(scenario, controller=obj)``.

The protocol (docs/own-controller.md): any object with ``step(t, state, setpoint) -> Command``,
optionally ``reset()`` (called once before the run) and ``name`` (the run's controller name; else
its class's). ``state`` is a ``vtolftc.State`` (position, velocity, quaternion w first, body rates;
the measured state when ``[sensors]`` is on, exactly what a built-in law is given), ``setpoint`` a
``vtolftc.Setpoint`` (the scenario's reference at t), and the command either the wrench,
``Command.wrench(thrust, torque)`` (thrust along body z [N], body torque [N m]), or the rotors,
``Command.rotors(f)`` (one thrust per rotor of the vehicle [N], vtolftc's numbering,
``vtolftc.model.airframe``), which is the wrench those thrusts make through the vehicle's mixer
(12) (its effectiveness matrix) and is allocated as any wrench (the same thrusts when they are inside
[f_min, f_max] and the vehicle has four rotors; with more, the least-norm ones that make that wrench).

The run: the plant, faults, sensors, wind, rotor stage, log and statistics are the compiled loop's,
advanced one control period per call (``bridge.period``: the command in, ``loop.run_steps`` on
scratch made once, the next state and reference out, in one compiled call), so only the user's
``step`` is Python. A ``step`` that raises or returns something that is not a command, or a command
that is not finite, ends the run at that instant with status ``controller_error``; the data so far is
kept and ``SimulationResult.controller_error`` says what was wrong in one line.

The arrays of ``state`` and ``setpoint`` are the user's to keep: the compiled side never writes an
array the user still holds. It writes the next step's values into the same buffer, and hands over the
same two objects, only when the user kept nothing of the last ones (no reference to either object, to
any of their arrays or to a view of them: ``sys.getrefcount``, ``_Views.kept``); otherwise into a
fresh buffer with fresh objects. Making nine NumPy views and two objects costs about 1.9 us a step,
more than the rest of the bridge together.
"""

from __future__ import annotations

import math
import sys
import time
import traceback
from collections.abc import Callable
from dataclasses import replace

import numpy as np

from ..base import records as L
from ..control import python_spec
from ..errors import ConfigTypeError
from ..model.actuators import mix_vehicle
from ..model.dynamics import stage_time
from ..scenario.validation import log_rows
from .bridge import IO_REF, IO_T, IO_X, N_IO, NOT_FINITE, address_table, period
from .loop import init_loop, make_scratch, run_steps
from .packing import pack_run
from .result import SimulationResult
from .stepping import Command, Setpoint, State

_F64 = np.dtype(np.float64)
_REAL = frozenset((float, np.float64))
# the fields of bridge.io
_P, _V, _Q, _W = (slice(IO_X + i, IO_X + i + m) for i, m in ((L.X_P, 3), (L.X_V, 3), (L.X_Q, 4), (L.X_W, 3)))
_RP, _RV, _RA, _RJ, _RS = (slice(IO_REF + i, IO_REF + i + 3) for i in (L.RO_P, L.RO_V, L.RO_A, L.RO_J, L.RO_S))
_TAIL = slice(IO_REF + L.RO_PSI, IO_T + 1)  # yaw, its two derivatives, t
assert (L.RO_PSI_D, L.RO_PSI_DD, IO_T) == (L.RO_PSI + 1, L.RO_PSI + 2, IO_REF + L.RO_PSI + 3)

PROGRESS_EVERY_S = 0.2  # wall time between progress calls [s]


def controller_name(obj) -> str:
    """The name a Python controller's runs carry: its ``name`` attribute, else its class's name."""
    name = getattr(obj, "name", None)
    return name if isinstance(name, str) and name else type(obj).__name__


def check_protocol(obj) -> None:
    """ConfigTypeError unless ``obj`` has a callable ``step`` (and ``reset``, if it has one, callable)."""
    if not callable(getattr(obj, "step", None)):
        raise ConfigTypeError(
            "controller", obj, "a controller name, or an object with step(t, state, setpoint) -> Command"
        )
    if hasattr(obj, "reset") and not callable(obj.reset):
        raise ConfigTypeError("controller.reset", obj.reset, "a method reset(), or no attribute reset")


class _BadCommand(Exception):
    pass


class _Views:
    """The ``State`` and ``Setpoint`` a Python controller is shown, views of one buffer ``io`` (bridge.IO_*).

    ``kept()``: whether anything but this record holds either object, one of their arrays, or a view of
    the buffer (the references counted against those counted when they were made)."""

    def __init__(self):
        self.io = io = np.empty(N_IO)  # what the user is shown at a control step (bridge.IO_*)
        self.state = state = object.__new__(State)  # without the dataclasses' __init__ (frozen: slow)
        d = state.__dict__
        d["position"], d["velocity"], d["quaternion"], d["omega"] = io[_P], io[_V], io[_Q], io[_W]
        self.setpoint = setpoint = object.__new__(Setpoint)
        self.sp = d = setpoint.__dict__
        d["position"], d["velocity"], d["acceleration"], d["jerk"], d["snap"] = (io[_RP], io[_RV], io[_RA], io[_RJ],
                                                                                 io[_RS])  # fmt: skip
        self.held = (io, state, setpoint, *state.__dict__.values(), d["position"], d["velocity"], d["acceleration"],
                     d["jerk"], d["snap"])  # fmt: skip
        del io, state, setpoint  # counted as the run's loop will count them: held by this record alone
        self.mine = self._count()

    def _count(self) -> int:
        return sum(map(sys.getrefcount, self.held))

    def kept(self) -> bool:
        return self._count() != self.mine

    def show(self) -> float:
        """The buffer's yaw and its derivatives into the setpoint; returns the buffer's t."""
        d = self.sp
        d["yaw"], d["yaw_rate"], d["yaw_acceleration"], t = self.io[_TAIL].tolist()
        return t


def _wrench(cmd, to_wrench, n_rotors) -> tuple[float, np.ndarray]:
    """(thrust, torque) of a command (``Command.wrench`` or ``Command.rotors``), or _BadCommand saying why."""
    thrust = getattr(cmd, "thrust", _MISSING)
    torque = getattr(cmd, "torque", _MISSING)
    if thrust is _MISSING or torque is _MISSING:
        raise _BadCommand(f"step returned {type(cmd).__name__}, not a vtolftc.Command (Command.wrench or Command.rotors)")
    if thrust is None:
        w = to_wrench(_finite(getattr(cmd, "rotor_thrusts", None), n_rotors, "rotor_thrusts"))
        return float(w[0]), w[1:4]
    if not (type(torque) is np.ndarray and torque.shape == (3,) and torque.dtype == np.float64):
        torque = _finite(torque, 3, "torque")  # the general case; Command.wrench gives the fast one
    try:
        thrust = float(thrust)
    except (TypeError, ValueError):
        raise _BadCommand(f"its thrust is {thrust!r}, not a number") from None
    if not (math.isfinite(thrust) and math.isfinite(torque[0]) and math.isfinite(torque[1]) and math.isfinite(torque[2])):
        raise _BadCommand(f"its command is not finite: thrust {thrust}, torque {torque.tolist()}")
    return thrust, torque


_MISSING = object()


def _finite(v, n: int, what: str) -> np.ndarray:
    try:
        a = np.asarray(v, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise _BadCommand(f"its {what} is {v!r}, not {n} numbers") from None
    if a.size != n:
        raise _BadCommand(f"its {what} has {a.size} numbers, not {n}")
    if not np.all(np.isfinite(a)):
        raise _BadCommand(f"its {what} is not finite: {a.tolist()}")
    return a


def fly(
    flown,
    obj,
    *,
    stop: Callable[[], bool] | None = None,
    progress: Callable[[float, float], None] | None = None,
    spec: str | None = None,
) -> SimulationResult:
    """Fly the scenario ``flown`` with the Python controller ``obj`` (see the module's docstring).

    ``spec``: the text that made ``obj`` (``module:factory(...)``), recorded in the run's
    ``controller.name`` so that its folder flies it again; None records ``<python NAME>``."""
    check_protocol(obj)
    name = controller_name(obj)
    flown = flown.with_controller_record(replace(flown.controller, name=spec or python_spec.object_label(name)))
    run = pack_run(flown, name, law="python")
    n = run.n_steps
    every = int(run.sim[L.SIM_CTRL_EVERY])
    log = np.zeros((log_rows(flown.sim), L.N_LOG))
    stats = np.zeros(L.N_STAT)
    lp = np.zeros(L.N_LOOP)
    init_loop(lp, stats, run.ref)
    args = run.loop_args(log, stats, lp)
    scratch = make_scratch()
    tab = address_table(args, scratch)  # args and scratch are held until the run ends
    n_rotors = flown.vehicle.n_rotors

    def to_wrench(f: np.ndarray) -> np.ndarray:  # the vehicle's mixer (12)
        w = np.empty(4)
        mix_vehicle(f, run.veh, w)
        return w

    if callable(getattr(obj, "reset", None)):
        obj.reset()
    error = tb = None
    t0 = time.perf_counter()
    shown = _Views()
    code = period(tab, -1, 0.0, 0.0, 0.0, 0.0, shown.io)  # the first step's state and reference; loads the code
    first_s = time.perf_counter() - t0
    last = t0
    k = 0
    while code == L.EXIT_RUNNING:
        if stop is not None and stop():
            lp[L.LOOP_STATUS] = L.EXIT_INTERRUPTED
            code = run_steps(*args, k + 1, scratch)
            break
        t = shown.show()
        try:
            cmd = obj.step(t, shown.state, shown.setpoint)
        except Exception as exc:  # the user's code: its error ends the run with a named status
            error = f"{name}.step raised at t = {t:.6g} s: {type(exc).__name__}: {exc}"
            tb = traceback.format_exc()
        else:
            torque = cmd.torque if type(cmd) is Command else None
            if type(torque) is np.ndarray and type(cmd.thrust) in _REAL and torque.dtype is _F64 and torque.shape == (3,):
                thrust, (tx, ty, tz) = float(cmd.thrust), torque.tolist()  # Command.wrench: finite is checked compiled
            else:
                try:
                    thrust, torque = _wrench(cmd, to_wrench, n_rotors)
                    tx, ty, tz = torque.tolist()
                except _BadCommand as exc:
                    error = f"{name}.step at t = {t:.6g} s: {exc}"
        if error is None:
            k_stop = min(k + every, n + 1)
            if shown.kept():  # the user holds part of this step's: the next is written elsewhere
                shown = _Views()
            code = period(tab, k_stop, thrust, tx, ty, tz, shown.io)  # Python floats: numba types them fastest
            if code == NOT_FINITE:
                error = f"{name}.step at t = {t:.6g} s: its command is not finite: thrust {thrust}, torque {[tx, ty, tz]}"
            k = k_stop
        if error is not None:
            lp[L.LOOP_STATUS] = L.EXIT_CONTROLLER_ERROR
            code = run_steps(*args, int(lp[L.LOOP_K]) + 1, scratch)  # logs this instant and ends the run
            break
        if progress is not None:
            now = time.perf_counter()
            if now - last >= PROGRESS_EVERY_S:
                last = now
                progress(stage_time(int(lp[L.LOOP_K]), flown.sim.dt, 0), flown.sim.t_final)
    wall = time.perf_counter() - t0 - first_s
    return SimulationResult.from_loop(
        flown, name, code, log[: int(lp[L.LOOP_N_LOG])].copy(), stats.copy(), lp, run.stage_kind, max(wall, 0.0),
        first_s, controller_error=error, controller_traceback=tb,
    )  # fmt: skip



def is_import_path(name: str) -> bool:
    """Whether a ``--controller`` value names a Python controller (``module:factory``, or the label
    ``<python NAME>`` a run records for an object)."""
    return python_spec.names_python(name)


def load_controller(path: str, scenario):
    """The Python controller ``path`` names, made for ``scenario``: ``module:factory`` gives
    ``factory(scenario)``, ``module:factory(a, key=value)`` gives ``factory(scenario, a, key=value)``,
    the arguments read as Python literals (``vtolftc.control.python_spec``; nothing is executed to
    read them).

    The module is imported as ``import module`` would from the current folder (which is put on
    the path). Every mistake is a ConfigError naming the path and what went wrong, in one line.
    """
    import importlib
    import os
    import sys

    from ..errors import ConfigError

    if python_spec.is_object_label(path):
        raise ConfigError("controller.name", path, "a controller that can fly again: this run's was a Python object "
                          "handed to simulate() without its controller_spec; give --controller module:factory")  # fmt: skip
    spec = python_spec.parse(path)
    module_name, attr = spec.module, spec.attr
    if os.getcwd() not in sys.path:
        sys.path.insert(0, os.getcwd())
    try:
        module = importlib.import_module(module_name)
    except Exception as exc:  # the user's module: whatever it raised is said in one line
        raise ConfigError("--controller", path, f"an importable module (importing {module_name!r} raised "
                          f"{type(exc).__name__}: {exc}; it must be importable from the current folder or "
                          "the environment, on every machine that flies it)") from None  # fmt: skip
    factory = module
    for part in attr.split("."):
        if not hasattr(factory, part):
            raise ConfigError("--controller", path, f"a name {module_name!r} defines ({attr!r} is not there)")
        factory = getattr(factory, part)
    if not callable(factory):
        raise ConfigError("--controller", path, f"a class or factory taking the Scenario ({attr} is a {type(factory).__name__})")
    kwargs = dict(spec.kwargs)
    _check_arguments(factory, attr, path, spec.args, kwargs)
    try:
        obj = factory(scenario, *spec.args, **kwargs)
    except Exception as exc:
        raise ConfigError("--controller", path, f"a factory that accepts the Scenario{' and these arguments' if kwargs or spec.args else ''} "
                          f"({attr}(scenario, ...) raised {type(exc).__name__}: {exc})") from None  # fmt: skip
    if not callable(getattr(obj, "step", None)):
        raise ConfigError("--controller", path, f"an object with step(t, state, setpoint) ({attr}(scenario) gave a "
                          f"{type(obj).__name__} without one)")  # fmt: skip
    return obj


def _check_arguments(factory, attr: str, path: str, args: tuple, kwargs: dict) -> None:
    """ConfigError, in one line, when ``factory(scenario, *args, **kwargs)`` cannot bind: a key it
    does not take (with the nearest one it does), too many arguments, a required one missing."""
    import difflib
    import inspect

    from ..errors import ConfigError

    try:
        sig = inspect.signature(factory)
    except (TypeError, ValueError):
        return  # a builtin or C callable: its own call says what is wrong
    try:
        sig.bind(None, *args, **kwargs)
    except TypeError as exc:
        params = [n for n, p in list(sig.parameters.items())[1:] if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)]
        unknown = [k for k in kwargs if k not in sig.parameters]
        if unknown and not any(p.kind is p.VAR_KEYWORD for p in sig.parameters.values()):
            near = difflib.get_close_matches(unknown[0], params, n=1)
            hint = f"; did you mean {near[0]!r}?" if near else ""
            raise ConfigError("--controller", path, f"keys of {attr} ({', '.join(params) or 'none beside the scenario'}): "
                              f"{unknown[0]!r} is not one{hint}") from None  # fmt: skip
        raise ConfigError("--controller", path, f"arguments {attr}(scenario, ...) accepts ({exc}); it takes "
                          f"{', '.join(params) or 'only the scenario'}") from None  # fmt: skip
