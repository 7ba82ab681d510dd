"""The compiled kernels written out in lane form: the same source, one vehicle per lane of a block.

A block holds ``LANES`` vehicles side by side: every array a kernel reads or writes is flat, each of its
numbers ``LANES`` lanes wide (``x`` (N_X,) becomes N_X * LANES numbers, number i of lane l at
i * LANES + l), and a kernel called with a lane reads and writes that lane only. A loop over the lanes
of a block is then a loop of unit stride, with no call in it (every function is inlined), over arrays
declared not to alias: the form LLVM's loop vectoriser takes, 4 or 8 vehicles an instruction. This
module writes that form from the kernels' own source, as ``vtolftc.flight.transpile`` writes their C
(with its type inference), so a law is still written once: ``python -m vtolftc.flight.lanes``
rewrites ``vtolftc/sim/lane_kernels.py``, and ``tests/test_lanes.py`` checks that the file is what
this module writes today. Why each rule, and what it measured: docs/design.md, "The lane form".

The translation, function by function (each specialised to its argument types, as the C is):

* an array argument becomes two, the block and an offset in numbers (``x, x__o``: the C's pointer
  arithmetic), a view ``a[i:]`` or ``a[i]`` passes ``a, a__o + i`` (times the trailing sizes), and a
  number ``a[i, j]`` is read as ``a[(a__o + i n + j) * LANES + lane_]``;
* a function with an array argument takes the lane, ``lane_``, last; one of numbers alone does not;
* a loop of a known trip count is unrolled; a loop to the rotor count runs to ``MAX_ROTORS``, and one
  a module bounds in ``LANE_BOUNDS`` to its bound, each pass guarded by the count; other loops stay;
* ``exp``, ``tanh``, ``sin``, ``cos``, ``tan``, ``atan2``, ``asin`` and ``atan``, of ``elementary`` as
  the package's kernels call them or of ``math``, become ``vtolftc.base.elementary``'s (the C
  library's are calls, which keep a loop scalar), and a float's
  ``%`` by a positive constant ``elementary.mod``; ``sqrt``, ``fabs``, ``copysign``, ``floor`` and
  ``ceil`` stay ``math``'s (single instructions, vectorised as they are);
* a module constant is read through its module, so the file names where each comes from;
* each root gets a block function, ``<name>_block``, compiled with the arrays declared not to alias
  (``vtolftc._jit.lanes``): its number arguments become arrays of ``LANES``, a number it returns is
  written to a last array ``ret_``; a root with ``SWITCHES`` also gets a variant compiled with the
  switches' values, which its block runs when every lane holds them; a masked root's block runs the
  lanes its first argument ``mask_`` marks; a root of more than ``CALL_ARGS`` arguments in lane form
  is entered on whole arrays (``WHOLE``: numba cannot inline a call CPython makes through ``*args``);
* a function that keeps a loop, itself or through a callee, and that another function calls, is
  compiled once and called (``kernel``), with the loops of what only such functions reach kept as
  written: its lane loop stays scalar anyway, and inlined and unrolled it cost minutes to compile;
* ``vtolftc.sim.lane_loop``'s loop over a block is copied once for each law as ``<law>_fly`` (its
  helpers once), naming that law's blocks.

A lane function gives its scalar kernel's result to the bit: both call the same elementary functions.
A law of one's own written with ``math.tanh`` (the C library's) would be flown in lanes with
``elementary.tanh``, and differ from its scalar runs by their few ulp.
"""

from __future__ import annotations

import ast
import copy
import math
import sys
import types
from pathlib import Path

import numpy as np

from .. import __version__
from ..base import elementary
from ..base import records as L
from ..control import registry, rftc
from ..model import actuators, dynamics, fdi, references
from .csource import ALLOCATE_ARGS, ALLOCATED_ARGS, FDI_ARGS, MARK_ARGS, STEP_ARGS
from .transpile import BOOL, INT, REAL, Spec, TranspileError, Transpiler, is_array, is_tuple, python_function

TARGET = Path(__file__).resolve().parent.parent / "sim" / "lane_kernels.py"
LOOP = TARGET.parent / "lane_loop.py"  # the loop in lane form: its driver, copied for each law
KEPT = ("sqrt", "fabs", "copysign", "floor", "ceil", "isnan", "isfinite", "isinf")  # math's own: intrinsics
LANE = "lane_"  # the lane argument (no kernel has a name of this form)
OFF = "__o"  # an array argument's offset (in numbers) into its block: the C's pointer arithmetic
WIDTH = "LANES"  # the lanes of a block: a constant of the generated module
LANES = 16  # its value: 2 x 8 float64 of AVX-512, 4 x 4 of AVX2
RECORDS = "vtolftc.base.records"
CALL_ARGS = 30  # CPython calls a function of more arguments through *args (its STACK_USE_GUIDELINE), which numba
# cannot inline: a root called with more from its block gets an entry on whole arrays (``WHOLE``)
WHOLE = "__whole"
UNROLL_NODES = 40_000  # a loop is unrolled while its copies hold at most this many syntax nodes in all
SCALARS = (REAL, INT, BOOL)
A = ("a", ())
# the plant's RK4 step (``vtolftc.model.dynamics.rk4_step``): x, h, veh, sig (3, N_CH), wrench (3, 4),
# rotor (3, MAX_ROTORS), ks (4, N_X), xs, r_work (3, 3), dist (6,)
RK4_ARGS = (A, REAL, A, ("a", (L.N_CH,)), ("a", (4,)), ("a", (L.MAX_ROTORS,)), ("a", (L.N_X,)), A, ("a", (3,)), A)


# Switches: record fields that gate whole branches, which LLVM's cost model will not if-convert, and which the
# lanes of a block usually share. A root's block whose lanes all hold the value given runs a variant of
# the root compiled with it (the other branch gone): the plant without its drag, gyroscopic and tilt terms;
# rftc with its command filter (the derivative estimates' reads and writes under per-lane conditions keep
# the loop scalar: docs/design.md, "The lane form").
SWITCHES = {"rftc": {"cp": {"C_DERIV": float(rftc.DERIV_FILTERED_COMMAND)}}}


# the loop's phases (``vtolftc.sim.loop``, ``vtolftc.model.dynamics``): the rotor stage's command, the control status,
# lock-in-place, a log row, the signals and the wrench at the RK4 stage times, the rotors' lag, the checks after a step
_TERMS, _DECAY = ("a", (4,)), ("a", (3,))
STAGE_ARGS = (INT, REAL, INT, A, A, A, A, A, A, A, A, A, A, A)
STATUS_ARGS = (INT, INT, REAL, A, A, A, A, BOOL, A, A, A)
HELD_ARGS = (REAL, A, A, A, INT)
LOG_ARGS = (A, REAL, A, A, _TERMS, A, A, A, INT, A, A, A, REAL, A, A, A, A, _DECAY, A, A, BOOL, A, A, A, ("a", (3,)),
            A)  # fmt: skip
SIGNALS_ARGS = (INT, BOOL, REAL, _TERMS, A, A, A, INT, ("a", (L.N_CH,)))
WRENCH_ARGS = (INT, REAL, REAL, A, A, BOOL, A, A, _DECAY, A, A, ("a", (L.N_CH,)), ("a", (4,)), ("a", (L.MAX_ROTORS,)))
ROTOR_ARGS = (A, A, A, A, REAL, REAL, INT)
AFTER_ARGS = (A, REAL, A, A, A, A)
IDEAL = {"sim": {"SIM_ROTOR_STAGE": float(L.ROTOR_STAGE_NONE)}}  # without a rotor stage: no allocation in the loop


def roots() -> list[tuple]:
    """(block name, kernel, argument types, switches, masked) of every root written in lane form: each law's
    step and ``allocated`` hook, the rotor stage's allocator, marking and detector, the plant's RK4 step, the
    reference, and the loop's phases (``vtolftc.sim.loop``). A masked root's block takes a first argument
    ``mask_`` (LANES,) and runs the lanes it marks only."""
    from ..sim import loop  # the loop's phases (sim imports this package's generated module, not the generator)

    out = []
    for law in registry.LAWS:
        if law.selectable:
            out.append((f"{law.name}_step", law.step.py_func, STEP_ARGS, SWITCHES.get(law.name, {}), False))
            if law.allocated is not None:
                out.append((f"{law.name}_allocated", law.allocated.py_func, ALLOCATED_ARGS, {}, True))
    out.append(("allocate_wrench", actuators.allocate_wrench.py_func, ALLOCATE_ARGS, {}, False))
    out.append(("mark_out", actuators.mark_out.py_func, MARK_ARGS, {}, True))
    out.append(("fdi_step", fdi.fdi_step.py_func, FDI_ARGS, {}, True))
    out.append(("rk4_step", dynamics.rk4_step.py_func, RK4_ARGS, {"veh": {"VEH_PLANT_TERMS": 0.0}}, False))
    out.append(("eval_reference", references.eval_reference.py_func, (A, REAL, A), {}, False))
    out.append(("stage_command", loop.stage_command.py_func, STAGE_ARGS, IDEAL, False))
    out.append(("control_status", loop.control_status.py_func, STATUS_ARGS, IDEAL, False))
    out.append(("capture_held", loop.capture_held.py_func, HELD_ARGS, {}, True))
    out.append(("log_now", loop.log_now.py_func, LOG_ARGS, {}, False))
    out.append(("stage_signals", dynamics.stage_signals.py_func, SIGNALS_ARGS, {}, False))
    out.append(("stage_wrench", dynamics.stage_wrench.py_func, WRENCH_ARGS, {}, False))
    out.append(("advance_rotors", loop.advance_rotors.py_func, ROTOR_ARGS, {}, True))
    out.append(("after_step", loop.after_step.py_func, AFTER_ARGS, {}, False))
    return out


def _flat(statements) -> list:
    out = []
    for st in statements:
        out += st if isinstance(st, list) else [st]
    return out


def _field_offset(spec: Spec, field: str) -> int:
    """A switch field's offset: a constant of the root's module, or of the records."""
    v = spec.globals.get(field, getattr(L, field, None))
    if not isinstance(v, int):
        raise TranspileError(f"switch {field}: not a record field of {spec.func.__module__} or the records")
    return v


def _field_ref(spec: Spec, field: str) -> str:
    return f"{_alias(spec.func.__module__)}.{field}" if field in spec.globals else f"{_alias(RECORDS)}.{field}"


def _suffix(assume: dict) -> str:
    """The name of a variant: ``__`` and each switch field with its value (``__c_deriv2``)."""
    return "__" + "_".join(f"{k.lower()}{int(v)}" for k, v in sorted(assume.items()))


def _full(i) -> bool:
    return isinstance(i, ast.Slice) and i.lower is None and i.upper is None and i.step is None


def _add(a, b):
    if isinstance(a, ast.Constant) and isinstance(b, ast.Constant):
        return ast.Constant(a.value + b.value)
    if isinstance(b, ast.Constant) and b.value == 0:
        return a
    if isinstance(a, ast.Constant) and a.value == 0:
        return b
    return ast.BinOp(a, ast.Add(), b)


def _mul(a, b):
    if isinstance(a, ast.Constant) and isinstance(b, ast.Constant):
        return ast.Constant(a.value * b.value)
    if isinstance(a, ast.Constant) and a.value == 0:
        return a
    if isinstance(a, ast.Constant) and a.value == 1:
        return b
    if isinstance(b, ast.Constant) and b.value == 1:
        return a
    return ast.BinOp(a, ast.Mult(), b)


def _alias(module: str) -> str:
    return "_" + module.rsplit(".", 1)[-1].lstrip("_")


class _Lanes(ast.NodeTransformer):
    """One function's body in lane form (``spec``'s types decide which subscripts read one number)."""

    def __init__(self, writer: LaneWriter, spec: Spec, assume: dict | None = None, variants: frozenset = frozenset(),
                 unroll: bool = True):  # fmt: skip
        self.w = writer
        self.spec = spec
        self.unroll = unroll  # False: every loop kept as it is (a function no vectorised loop reaches)
        self.assume = assume or {}  # switch field -> the value a variant is compiled with
        self.variants = variants  # the functions (ids of their specs) that have that variant
        self.consts: dict[str, int] = {}  # locals that hold a compile-time int here (a loop's pass, q = L.X_Q)
        self.rotor_counts: set[str] = set()
        self.kept = False  # whether a loop is kept (``LaneWriter.called_kernels``)
        self.assigned: dict[str, int] = {}
        for n in ast.walk(spec.fdef):
            if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Store):
                self.assigned[n.id] = self.assigned.get(n.id, 0) + 1

    def _start(self, e, vt):
        """The flat element offset of subscript ``e`` of an array of type ``vt`` (translated index expressions)."""
        ids = list(e.slice.elts) if isinstance(e.slice, ast.Tuple) else [e.slice]
        dims = [None, *vt[1]]
        start = ast.Constant(0)
        for k, i in enumerate(ids):
            sliced = isinstance(i, ast.Slice)
            if sliced:
                if i.step is not None or any(not _full(j) for j in ids[k + 1 :]):
                    raise self.spec.err(e, "a view that is not contiguous")
                i = i.lower if i.lower is not None else ast.Constant(0)
            start = _add(start, _mul(self.visit(i), ast.Constant(math.prod(dims[k + 1 :]))))
            if sliced:
                break
        return start

    def _view(self, e):
        """(base array, element offset) of an array expression: a name, or a view of one."""
        if isinstance(e, ast.Name):
            return ast.Name(e.id, ast.Load()), ast.Name(e.id + OFF, ast.Load())
        if isinstance(e, ast.Subscript) and isinstance(e.value, ast.Name):
            start = self._start(e, self.spec.type_of(e.value))
            return ast.Name(e.value.id, ast.Load()), _add(ast.Name(e.value.id + OFF, ast.Load()), start)
        raise self.spec.err(e, f"array expression {ast.unparse(e)}: only a name or a view of one")

    def visit_Subscript(self, node):
        idx = node.slice
        field = idx.attr if isinstance(idx, ast.Attribute) else idx.id if isinstance(idx, ast.Name) else None
        if field in self.w.switch_offsets and self.spec.glob(idx) == self.w.switch_offsets[field]:
            self.w.reads.setdefault(id(self.spec), set()).add(field)
            if field in self.assume:
                return ast.Constant(self.assume[field])
        try:
            vt = self.spec.type_of(node.value)
        except TranspileError:
            vt = None
        if not is_array(vt):  # a tuple's element
            return self.generic_visit(node)
        if self.spec.type_of(node) not in SCALARS:
            raise self.spec.err(node, "a view is passed to a function or named, nothing else")
        base, off = self._view(node)  # one number: its place in the flat block, then the lane
        return ast.Subscript(base, _add(_mul(off, ast.Name(WIDTH, ast.Load())), ast.Name(LANE, ast.Load())), node.ctx)

    def visit_Assign(self, node):
        if len(node.targets) == 1 and isinstance(node.targets[0], ast.Name):
            name = node.targets[0].id
            if is_array(self.spec.env.get(name)):  # a named view: its array and its offset
                base, off = self._view(node.value)
                return [ast.Assign([ast.Name(name, ast.Store())], base), ast.Assign([ast.Name(name + OFF, ast.Store())], off)]
            v = self._constant(node.value)
            if v is not None and self.assigned.get(name, 0) <= 1:
                self.consts[name] = v
            if self._rotor_count(node.value):
                self.rotor_counts.add(name)
        for tg in node.targets:
            if isinstance(tg, ast.Tuple) and any(is_array(self.spec.env.get(getattr(t, "id", None))) for t in tg.elts):
                raise self.spec.err(node, "arrays unpacked from a tuple")
        return self.generic_visit(node)

    def _constant(self, e):
        """The int value of a compile-time constant expression (literals, module constants, + - *), or None."""
        if isinstance(e, ast.Constant) and isinstance(e.value, int) and not isinstance(e.value, bool):
            return e.value
        if isinstance(e, (ast.Name, ast.Attribute)) and not (isinstance(e, ast.Name) and e.id in self.spec.env):
            v = self.spec.glob(e)
            return v if isinstance(v, int) and not isinstance(v, bool) else None
        if isinstance(e, ast.Name) and e.id in self.consts:
            return self.consts[e.id]
        if isinstance(e, ast.UnaryOp) and isinstance(e.op, ast.USub):
            v = self._constant(e.operand)
            return None if v is None else -v
        if isinstance(e, ast.BinOp) and isinstance(e.op, (ast.Add, ast.Sub, ast.Mult)):
            a, b = self._constant(e.left), self._constant(e.right)
            if a is None or b is None:
                return None
            return a + b if isinstance(e.op, ast.Add) else a - b if isinstance(e.op, ast.Sub) else a * b
        return None

    def _rotor_count(self, e) -> bool:
        """Whether ``e`` is the vehicle's rotor count (it reads VEH_N_ROTORS, or is a local set from it)."""
        for n in ast.walk(e):
            if isinstance(n, ast.Attribute) and n.attr == "VEH_N_ROTORS":
                return True
            if isinstance(n, ast.Name) and n.id in self.rotor_counts:
                return True
        return False

    def visit_For(self, node):
        """A loop of a known trip count, unrolled: a loop in the lane loop keeps it scalar (LLVM vectorises
        innermost loops only). A loop to the rotor count runs to MAX_ROTORS, and one to a count its module
        bounds in ``LANE_BOUNDS`` to that bound, each pass guarded by the count; any other loop is kept
        (and keeps its block scalar)."""
        if not self.unroll:
            return self.generic_visit(node)
        args = node.iter.args
        bounds = [self._constant(a) for a in args]
        guard = None
        declared = self.spec.globals.get("LANE_BOUNDS", {})  # a module's loops of a bounded trip count
        if len(args) == 1 and bounds[0] is None:
            most = L.MAX_ROTORS if self._rotor_count(args[0]) else None
            if isinstance(args[0], ast.Name) and args[0].id in declared:
                most = declared[args[0].id]
            if most is not None:
                count = self.visit(copy.deepcopy(args[0]))
                guard = ast.Compare(ast.Name(node.target.id, ast.Load()), [ast.Lt()], [count])
                bounds = [most]
        if any(b is None for b in bounds) or any(isinstance(n, (ast.Break, ast.Continue)) for n in ast.walk(node)):
            self.kept = True
            return self.generic_visit(node)
        passes = range(*bounds)
        if len(passes) * sum(1 for _ in ast.walk(node)) > UNROLL_NODES:
            self.kept = True
            return self.generic_visit(node)
        out = []
        for v in passes:
            out.append(ast.Assign([ast.Name(node.target.id, ast.Store())], ast.Constant(v)))
            self.consts[node.target.id] = v
            body = _flat(self.visit(copy.deepcopy(st)) for st in node.body)
            out += [ast.If(copy.deepcopy(guard), body, [])] if guard is not None else body
        self.consts.pop(node.target.id, None)
        return out

    def visit_While(self, node):
        self.kept = True  # a loop of its own: see visit_For
        return self.generic_visit(node)

    def visit_BinOp(self, node):
        """A float's ``%`` by a positive constant becomes ``elementary.mod`` (Python's, to the bit; the
        compiled ``%`` of floats calls the C library's fmod)."""
        if isinstance(node.op, ast.Mod) and self.spec.type_of(node) == REAL:
            m = self.spec.glob(node.right) if not isinstance(node.right, ast.Constant) else node.right.value
            if not (isinstance(m, (int, float)) and m > 0):
                raise self.spec.err(node, "a float's % by anything but a positive constant has no lane form")
            return ast.Call(ast.Attribute(ast.Name("_elementary", ast.Load()), "mod", ast.Load()),
                            [self.visit(node.left), self.visit(node.right)], [])  # fmt: skip
        return self.generic_visit(node)

    def visit_Call(self, node):
        f = node.func
        spec = self.spec
        if spec.math_function(f) is not None:  # math.X, or elementary.X as the package's kernels write it
            node = self.generic_visit(node)
            if f.attr in elementary.STANDS_FOR:
                node.func = ast.Attribute(ast.Name("_elementary", ast.Load()), f.attr, ast.Load())
            elif f.attr not in KEPT:
                raise spec.err(node, f"math.{f.attr} has no lane form")
            return node
        obj = spec.glob(f)
        py = python_function(obj)
        if py is None or obj in (min, max, abs, int, float, bool):
            return self.generic_visit(node)
        argtypes = tuple(spec.type_of(a) for a in node.args)
        callee = self.w.tr.spec(py, argtypes)
        self.w.reached(callee)
        self.w.calls.setdefault(id(self.spec), set()).add(id(callee))
        args = []
        for a, t in zip(node.args, argtypes, strict=True):
            args += list(self._view(a)) if is_array(t) else [self.visit(a)]
        if len(args) + self.w.laned(callee) > CALL_ARGS:
            raise spec.err(node, f"a call of {len(args) + 1} arguments in lane form: numba cannot inline it "
                           f"(CPython passes more than {CALL_ARGS} as *args)")
        node.args = args
        node.func = ast.Name(self.w.name_of(callee) + (_suffix(self.assume) if id(callee) in self.variants else ""),
                             ast.Load())  # fmt: skip
        if self.w.laned(callee):
            node.args.append(ast.Name(LANE, ast.Load()))
        return node

    def visit_Name(self, node):
        if node.id in self.spec.env or not isinstance(node.ctx, ast.Load):
            return node
        value = self.spec.glob(node)
        if isinstance(value, (bool, int, float)) and not isinstance(value, type):
            return ast.Attribute(ast.Name(_alias(self.spec.func.__module__), ast.Load()), node.id, ast.Load())
        return node

    def visit_Attribute(self, node):
        base = self.spec.glob(node.value)
        if base is np:  # np.nan, np.inf: math's
            value = getattr(np, node.attr)
            if not (isinstance(value, float) and getattr(math, node.attr, None) is not None):
                raise self.spec.err(node, f"np.{node.attr} has no lane form")
            return ast.Attribute(ast.Name("math", ast.Load()), node.attr, ast.Load())
        if isinstance(base, types.ModuleType) and base is not math:
            self.w.modules.add(base.__name__)
            return ast.Attribute(ast.Name(_alias(base.__name__), ast.Load()), node.attr, ast.Load())
        return self.generic_visit(node)


class _Types(Spec):
    """A kernel's types, inferred as for C, with no C written."""

    def _block(self, body, depth: int) -> list[str]:
        return []


class _TypesOnly(Transpiler):
    spec_class = _Types


class LaneWriter:
    """Writes the lane form of the kernels reached from ``roots()``, callees first."""

    def __init__(self, roots_: list[tuple]):
        self.tr = _TypesOnly()
        self.roots = [(r[0], self.tr.spec(r[1], r[2]), r[3], r[4]) for r in roots_]
        self.switch_offsets: dict[str, int] = {}  # switch field -> its offset in its record
        for _, spec, switches, _ in self.roots:
            for fields in switches.values():
                for f in fields:
                    self.switch_offsets[f] = _field_offset(spec, f)
        self.reads: dict[int, set[str]] = {}  # spec -> the switch fields its own body reads
        self.calls: dict[int, set[int]] = {}  # spec -> the specs it calls
        self.modules: set[str] = set()
        self.kept: set[int] = set()  # specs whose own body keeps a loop
        self.todo: list[Spec] = []  # reached from a root with its final types, each once
        self.seen: set[int] = set()
        for r in self.roots:
            self.reached(r[1])

    def reached(self, spec: Spec) -> None:
        if id(spec) not in self.seen:
            self.seen.add(id(spec))
            self.todo.append(spec)

    def laned(self, spec: Spec) -> bool:
        return any(is_array(t) for t in spec.argtypes)

    def name_of(self, spec: Spec) -> str:
        """``ln_`` and the C function's name (``vt_``): no kernel's local has a name of that form, and no name holds
        ``__``, which begins a variant's suffix."""
        name = "ln_" + spec.cname.removeprefix("vt_")
        if "__" in name:
            raise TranspileError(f"{spec.func.__module__}.{spec.func.__name__}: its lane name {name} holds '__'")
        return name

    def function(self, spec: Spec, assume: dict | None = None, variants: frozenset = frozenset(),
                 whole: bool = False, unroll: bool = True) -> str:  # fmt: skip
        """The lane function of ``spec`` (with ``assume``: its variant); with ``whole``, the root's entry from its
        block, whose arrays are whole (no offsets: a call of more than ``CALL_ARGS`` arguments cannot be inlined);
        without ``unroll``, its loops as they are (``LaneWriter.scalar_only``)."""
        fdef = copy.deepcopy(spec.fdef)
        fdef.decorator_list = [ast.Name("leaf", ast.Load())]
        fdef.name = self.name_of(spec) + (_suffix(assume) if assume else "") + (WHOLE if whole else "")
        body = fdef.body
        if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
            body = body[1:]
        self.modules.add(spec.func.__module__)
        lanes = _Lanes(self, spec, assume, variants, unroll)
        body = _flat(lanes.visit(st) for st in body)
        if lanes.kept:
            self.kept.add(id(spec))
        where = f"{spec.func.__module__}.{spec.func.__name__}"
        clash = [n for n in spec.env if n == LANE or n.startswith("ln_") or n.endswith(OFF)]
        if clash:
            raise TranspileError(f"{where}: a local named {clash[0]!r}, a name of the lane form")
        doc = f"{where}, lane {LANE}." if self.laned(spec) else f"{where} (numbers only: no lane)."
        if assume:
            doc = doc[:-1] + ", " + ", ".join(f"{k} = {v!r}" for k, v in assume.items()) + " (a block's variant)."
        if whole:
            doc = doc[:-1] + ", on whole arrays (its block's entry)."
            body = [ast.Assign([ast.Name(a.arg + OFF, ast.Store())], ast.Constant(0))
                    for a, t in zip(fdef.args.args, spec.argtypes, strict=True) if is_array(t)] + body  # fmt: skip
        fdef.body = [ast.Expr(ast.Constant(doc)), *body]
        params = []
        for a, t in zip(fdef.args.args, spec.argtypes, strict=True):
            params += [a, ast.arg(a.arg + OFF)] if is_array(t) and not whole else [a]
        fdef.args.args = params + ([ast.arg(LANE)] if self.laned(spec) else [])
        fdef.returns = None
        for a in fdef.args.args:
            a.annotation = None
        return ast.unparse(ast.fix_missing_locations(fdef))

    def called_kernels(self) -> set[int]:
        """The specs compiled once and called, not inlined: each keeps a loop, itself or through a callee (its
        lane loop stays scalar anyway), and is called by another function (a root only its block calls is
        inlined there, so that a variant whose switch makes the call dead, as the rotor stage's without an
        allocation, still vectorises). Inlined at numba's level, the allocator took minutes and gigabytes to
        compile in every function that reached it."""
        looped = set(self.kept)
        grew = True
        while grew:
            grew = False
            for k, callees in self.calls.items():
                if k not in looped and callees & looped:
                    looped.add(k)
                    grew = True
        called = {c for cs in self.calls.values() for c in cs}
        return looped & called

    def scalar_only(self) -> set[int]:
        """The specs no vectorised loop reaches: the called kernels (``called_kernels``) and what only they call.
        Their loops are kept as written: unrolled, the quadrotor's allocator alone was 48,000 syntax nodes
        inlined into one kernel, which numba took minutes and gigabytes to compile."""
        callers: dict[int, set[int]] = {}
        for k, callees in self.calls.items():
            for c in callees:
                callers.setdefault(c, set()).add(k)
        out = set(self.called_kernels())
        grew = True
        while grew:
            grew = False
            for c, ks in callers.items():
                if c not in out and ks <= out:
                    out.add(c)
                    grew = True
        return out

    def whole(self, spec: Spec) -> bool:
        """Whether a root's block calls its entry on whole arrays (``WHOLE``): its lane form has too many arguments."""
        return len(spec.argtypes) + sum(is_array(t) for t in spec.argtypes) + 1 > CALL_ARGS

    def _depending(self, root: Spec, fields) -> frozenset:
        """The functions reached from ``root`` that read one of ``fields``, themselves or through a callee."""
        reach, todo = set(), [id(root)]
        while todo:
            k = todo.pop()
            if k not in reach:
                reach.add(k)
                todo += self.calls.get(k, ())
        dep = {k for k in reach if self.reads.get(k, set()) & set(fields)}
        grew = True
        while grew:
            grew = False
            for k in reach - dep:
                if self.calls.get(k, set()) & dep:
                    dep.add(k)
                    grew = True
        return frozenset(dep)

    def block(self, name: str, spec: Spec, switches: dict | None = None, masked: bool = False) -> str:
        params = list(spec.params)
        whole = self.whole(spec)
        args = [f"{p}[{LANE}]" if not is_array(t) else p if whole else f"{p}, 0"
                for p, t in zip(params, spec.argtypes, strict=True)]  # fmt: skip
        if is_tuple(spec.ret):
            raise TranspileError(f"{name}: a root returning a tuple has no block form")
        if whole and switches:
            raise TranspileError(f"{name}: a root of more than {CALL_ARGS} arguments in lane form has no switches")
        call = f"{self.name_of(spec)}{WHOLE if whole else ''}({', '.join([*args, LANE])})"
        sig = ", ".join((["mask_"] if masked else []) + params + (["ret_"] if spec.ret is not None else []))
        scalars = [p for p, t in zip(params, spec.argtypes, strict=True) if not is_array(t)]
        doc = (
            f"{spec.func.__module__}.{spec.func.__name__} on every lane of a block: each array flat, each of its "
            f"numbers LANES lanes side by side{', ' + ', '.join(scalars) + ' (LANES,)' if scalars else ''}"
            f"{', the results into ret_ (LANES,)' if spec.ret is not None else ''}."
        )
        stmt = f"ret_[{LANE}] = {call}" if spec.ret is not None else call
        if masked:
            doc = doc[:-1] + ", on the lanes mask_ (LANES,) marks."
            stmt = f"if mask_[{LANE}]:\n            {stmt}"
        loop = f"for {LANE} in range({WIDTH}):\n        {stmt}\n"
        if not switches:
            return f"@lanes\ndef {name}_block({sig}):\n    {doc!r}\n    {loop}"
        tests = " and ".join(f"{arr}[{_field_ref(spec, f)} * {WIDTH} + {LANE}] == {v!r}" for arr, fs in switches.items()
                             for f, v in fs.items())  # fmt: skip
        assume = {f: v for fs in switches.values() for f, v in fs.items()}
        plain = loop.replace(f"{self.name_of(spec)}(", f"{self.name_of(spec)}{_suffix(assume)}(")
        plain = plain.replace("\n    ", "\n        ")
        general = loop.replace("\n    ", "\n        ")
        return (
            f"@lanes\ndef {name}_block({sig}):\n    {doc!r}\n"
            f"    same = True  # every lane at the switches' values: the variant compiled with them\n"
            f"    for {LANE} in range({WIDTH}):\n        same = same and {tests}\n"
            f"    if same:\n        {plain}    else:\n        {general}"
        )

    def source(self) -> str:
        written = []
        k = 0
        while k < len(self.todo):  # breadth first from the roots: every function written is called
            written.append((self.todo[k], self.function(self.todo[k])))
            k += 1
        scalar = self.scalar_only()  # known once every function is written: written again with its loops kept
        kernels = self.called_kernels()
        written = [(sp, self.function(sp, unroll=False) if id(sp) in scalar else src) for sp, src in written]
        called = {c for cs in self.calls.values() for c in cs}
        # callees before their callers, as in the C; a root its block enters on whole arrays only where it is called
        funcs = [src for spec, src in reversed(written) if not self.whole(spec) or id(spec) in called]
        for _, root, switches, _ in self.roots:
            if switches:
                assume = {f: v for fs in switches.values() for f, v in fs.items()}
                dep = self._depending(root, assume)
                funcs += [self.function(s, assume, dep, unroll=id(s) not in scalar) for s in reversed(self.todo)
                          if id(s) in dep]  # fmt: skip
        funcs += [self.function(s, whole=True) for _, s, _, _ in self.roots if self.whole(s)]
        called_ln = {self.name_of(s) for s in self.todo if id(s) in kernels}
        funcs = [_as_kernel(f) if _base_name(f) in called_ln else f for f in funcs]
        blocks = [self.block(name, s, sw, m) for name, s, sw, m in self.roots]
        blocks += driver_source()
        mods = sorted(self.modules - {"vtolftc.base.elementary"})
        head = [
            f'"""The kernels in lane form, generated by vtolftc.flight.lanes from the package\'s source '
            f'(vtolftc {__version__}): do not edit.\n\nEach function names the kernel it is; see '
            'vtolftc.flight.lanes for the translation."""',
            "",
            "# ruff: noqa",
            "import math",
            "",
            "from .._jit import kernel, lane_driver, lanes, leaf",
            "from ..base import elementary as _elementary",
        ]
        tail = [f"{WIDTH} = {LANES}  # the lanes of a block: every array is flat, a number's lanes side by side"]
        for m in mods:
            pkg, _, last = m.rpartition(".")
            rel = ".." + pkg.removeprefix("vtolftc.") if pkg != "vtolftc" else ".."
            head.append(f"from {rel} import {last} as {_alias(m)}")
        return "\n".join(head) + "\n\n" + "\n".join(tail) + "\n\n\n" + "\n\n\n".join(funcs + blocks) + "\n"


def _base_name(src: str) -> str:
    """The name of the kernel a lane function's source is of: a variant's or an entry's without its ``__`` suffix
    (``LaneWriter.name_of`` has none)."""
    return src.removeprefix("@leaf\ndef ").split("(", 1)[0].split("__", 1)[0]


def _as_kernel(src: str) -> str:
    """A lane function's source compiled as a kernel of its own (``LaneWriter.called_kernels``), not inlined."""
    return "@kernel\n" + src.removeprefix("@leaf\n")


NO_HOOK = (
    "@lanes\ndef no_allocated_block(mask_, cs, veh, h, unallocated):\n"
    "    'The allocated hook of a law without one: nothing.'\n"
)


def driver_source() -> list[str]:
    """``vtolftc.sim.lane_loop``'s driver written out once for each law as ``<law>_fly``, its law's blocks named
    (``no_allocated_block`` for a law without an ``allocated`` hook), after its helpers and row constants
    (read from its source: that module imports this one's output). A helper named ``*_block`` is a loop over
    the lanes, compiled as the roots' blocks are; one its ``INLINED`` names is inlined (``leaf``)."""
    tree = ast.parse(LOOP.read_text())
    consts, helpers, template = [], [], None
    inlined = next((ast.literal_eval(n.value) for n in tree.body if isinstance(n, ast.Assign)
                    and any(isinstance(t, ast.Name) and t.id == "INLINED" for t in n.targets)), ())  # fmt: skip
    for node in tree.body:
        if isinstance(node, ast.Assign) and all(
            isinstance(t, (ast.Name, ast.Tuple)) for t in node.targets
        ):
            names = [n.id for t in node.targets for n in ast.walk(t) if isinstance(n, ast.Name)]
            if names and all(n.split("_")[0] in ("FL", "IT", "BO") or n in ("N_FL", "N_IT", "N_BO") for n in names):
                consts.append(ast.unparse(node))
        elif isinstance(node, ast.FunctionDef):
            fdef = copy.deepcopy(node)
            block = node.name.endswith("_block")  # a loop over the lanes: its arrays not aliasing, as the roots' blocks
            deco = "leaf" if node.name in inlined else "lanes" if block else "lane_driver"
            fdef.decorator_list = [ast.Name(deco, ast.Load())]
            if fdef.name == "fly_block":
                template = fdef
            else:
                helpers.append(ast.unparse(fdef))
    if template is None:
        raise TranspileError(f"{LOOP}: no fly_block")
    out = ["\n".join(consts), NO_HOOK, *helpers]
    for law in registry.LAWS:
        if law.selectable:
            fdef = copy.deepcopy(template)
            fdef.name = f"{law.name}_fly"
            names = {"law_step_block": f"{law.name}_step_block",
                     "law_allocated_block": f"{law.name}_allocated_block" if law.allocated is not None
                     else "no_allocated_block"}  # fmt: skip
            for n in ast.walk(fdef):
                if isinstance(n, ast.Name) and n.id in names:
                    n.id = names[n.id]
            doc = fdef.body[0].value
            doc.value = f"vtolftc.sim.lane_loop.fly_block for {law.name}: " + doc.value
            out.append(ast.unparse(fdef))
    return out


def generated() -> str:
    return LaneWriter(roots()).source()


def main() -> None:
    TARGET.write_text(generated())
    print(f"wrote {TARGET}")


if __name__ == "__main__":
    sys.exit(main())
