"""The compiled kernels written out in lane form: the same source, one vehicle per lane of a block.

A block holds W vehicles side by side: every array a kernel reads or writes gains a last axis of W
lanes (``x`` (N_X,) becomes (N_X, W), ``r_work`` (3, 3) becomes (3, 3, W)), and the kernel, called
with a lane ``l``, reads and writes lane ``l`` only. A loop over the lanes of a block is then a loop
of unit stride, with no call in it (every function is inlined), over arrays declared not to alias:
the form LLVM's loop vectoriser takes, 4 or 8 vehicles per instruction. This module writes that
form from the kernels' own source, as ``vtolftc.flight.transpile`` writes their C, so a law is
still written once: ``python -m vtolftc.flight.lanes`` rewrites ``vtolftc/sim/lane_kernels.py``
and ``tests/test_lanes.py`` checks that the file is what this module writes today.

The translation, function by function (each specialised to its argument types as the C is, with
the types ``transpile`` infers):

* a subscript that reads or writes one number of an array (as many indices as the array has
  dimensions) gets the lane as its last index, ``a[i]`` -> ``a[i, l]``; a slice stays a view, its
  lane axis last (``x[3:7]`` is (4, W));
* a function with an array argument gets the lane as a last argument, and its calls pass it on;
  a function of numbers alone is written with its body translated and no lane;
* ``math.exp``, ``tanh``, ``sin``, ``cos``, ``atan2``, ``asin``, ``atan`` and ``tan`` become the
  branch-free functions of ``vtolftc.base.elementary`` (the C library's are calls, which keep a
  loop scalar); ``sqrt``, ``fabs``, ``copysign``, ``floor`` and ``ceil`` stay ``math``'s (one
  instruction each, vectorised as they are);
* a module constant is read through its module, so the file names where each comes from;
* each root gets a block function, ``<name>_block``: its number arguments become arrays of W, its
  returned number is written to a last array ``ret_``, and its loop over the lanes is compiled with
  the arrays declared not to alias (``vtolftc._jit.lanes``).

A lane function gives its scalar kernel's result to the bit where the two use the same elementary
functions, and within the elementary functions' few ulp where the kernel calls the C library's
(``tests/test_lanes.py``).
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
from ..base import records as L
from ..control import registry
from ..model import actuators, dynamics, fdi, references
from .csource import ALLOCATE_ARGS, ALLOCATED_ARGS, FDI_ARGS, MARK_ARGS, STEP_ARGS
from .transpile import INT, REAL, Spec, TranspileError, Transpiler, _python_function, is_array, is_tuple

TARGET = Path(__file__).resolve().parent.parent / "sim" / "lane_kernels.py"
ELEMENTARY = ("exp", "tanh", "sin", "cos", "atan2", "asin", "atan", "tan")  # math -> vtolftc.base.elementary
KEPT = ("sqrt", "fabs", "copysign", "floor", "ceil", "isnan", "isfinite", "isinf")  # math's own: intrinsics
LANE = "lane_"  # the lane argument (no kernel has a name of this form)
SCALARS = (REAL, INT, "b")
A = ("a", ())
# the plant's RK4 step (``vtolftc.model.dynamics.rk4_step``): x, h, veh, sig (3, N_CH), wrench (3, 4),
# rotor (3, MAX_ROTORS), ks (4, N_X), xs, r_work (3, 3), dist (6,)
RK4_ARGS = (A, REAL, A, ("a", (L.N_CH,)), ("a", (4,)), ("a", (L.MAX_ROTORS,)), ("a", (L.N_X,)), A, ("a", (3,)), A)


def roots() -> list[tuple[str, object, tuple]]:
    """(block name, kernel, argument types) of every root written in lane form: each law's step and
    ``allocated`` hook, the rotor stage's allocator, marking and detector, and the plant's RK4 step."""
    out = []
    for law in registry.LAWS:
        if law.selectable:
            out.append((f"{law.name}_step", law.step.py_func, STEP_ARGS))
            if law.allocated is not None:
                out.append((f"{law.name}_allocated", law.allocated.py_func, ALLOCATED_ARGS))
    out.append(("allocate_wrench", actuators.allocate_wrench.py_func, ALLOCATE_ARGS))
    out.append(("mark_out", actuators.mark_out.py_func, MARK_ARGS))
    out.append(("fdi_step", fdi.fdi_step.py_func, FDI_ARGS))
    out.append(("rk4_step", dynamics.rk4_step.py_func, RK4_ARGS))
    out.append(("eval_reference", references.eval_reference.py_func, (A, REAL, A)))
    return out


def _alias(module: str) -> str:
    return "_" + module.rsplit(".", 1)[-1].lstrip("_")


class _Lanes(ast.NodeTransformer):
    """One function's body in lane form (``spec``'s types decide which subscripts read one number)."""

    def __init__(self, writer: LaneWriter, spec: Spec):
        self.w = writer
        self.spec = spec

    def _scalar_subscript(self, node) -> bool:
        try:
            vt = self.spec.type_of(node.value)
        except TranspileError:
            return False
        return is_array(vt) and not isinstance(node.slice, ast.Slice) and self.spec.type_of(node) in SCALARS

    def visit_Subscript(self, node):
        scalar = self._scalar_subscript(node)
        node = self.generic_visit(node)
        if scalar:
            idx = node.slice.elts if isinstance(node.slice, ast.Tuple) else [node.slice]
            node.slice = ast.Tuple([*idx, ast.Name(LANE, ast.Load())], ast.Load())
        return node

    def visit_Call(self, node):
        f = node.func
        spec = self.spec
        if isinstance(f, ast.Attribute) and spec.glob(f.value) is math:
            node = self.generic_visit(node)
            if f.attr in ELEMENTARY:
                node.func = ast.Attribute(ast.Name("_elementary", ast.Load()), f.attr, ast.Load())
            elif f.attr not in KEPT:
                raise spec.err(node, f"math.{f.attr} has no lane form")
            return node
        obj = spec.glob(f)
        py = _python_function(obj)
        if py is None or obj in (min, max, abs, int, float, bool):
            return self.generic_visit(node)
        callee = self.w.tr.spec(py, tuple(spec.type_of(a) for a in node.args))
        self.w.reached(callee)
        node = self.generic_visit(node)
        node.func = ast.Name(self.w.name_of(callee), ast.Load())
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

    def __init__(self, roots_: list[tuple[str, object, tuple]]):
        self.tr = _TypesOnly()
        self.roots = [(name, self.tr.spec(f, at)) for name, f, at in roots_]
        self.modules: set[str] = set()
        self.todo: list[Spec] = [s for _, s in self.roots]  # reached from a root with its final types
        self.seen: set[int] = {id(s) for s in self.todo}

    def reached(self, spec: Spec) -> None:
        if id(spec) not in self.seen:
            self.seen.add(id(spec))
            self.todo.append(spec)

    def laned(self, spec: Spec) -> bool:
        return any(is_array(t) for t in spec.argtypes)

    def name_of(self, spec: Spec) -> str:
        """``ln_`` and the C function's name (``vt_``): no kernel's local has a name of that form."""
        return "ln_" + spec.cname.removeprefix("vt_")

    def function(self, spec: Spec) -> str:
        fdef = copy.deepcopy(spec.fdef)
        fdef.decorator_list = [ast.Name("leaf", ast.Load())]
        fdef.name = self.name_of(spec)
        body = fdef.body
        if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
            body = body[1:]
        self.modules.add(spec.func.__module__)
        body = [_Lanes(self, spec).visit(st) for st in body]
        where = f"{spec.func.__module__}.{spec.func.__name__}"
        clash = [n for n in spec.env if n == LANE or n.startswith("ln_")]
        if clash:
            raise TranspileError(f"{where}: a local named {clash[0]!r}, a name of the lane form")
        doc = f"{where}, lane {LANE}." if self.laned(spec) else f"{where} (numbers only: no lane)."
        fdef.body = [ast.Expr(ast.Constant(doc)), *body]
        if self.laned(spec):
            fdef.args.args.append(ast.arg(LANE))
        fdef.returns = None
        for a in fdef.args.args:
            a.annotation = None
        return ast.unparse(ast.fix_missing_locations(fdef))

    def block(self, name: str, spec: Spec) -> str:
        params = list(spec.params)
        first = next(p for p, t in zip(params, spec.argtypes, strict=True) if is_array(t))
        args = [f"{p}[{LANE}]" if not is_array(t) else p for p, t in zip(params, spec.argtypes, strict=True)]
        if is_tuple(spec.ret):
            raise TranspileError(f"{name}: a root returning a tuple has no block form")
        call = f"{self.name_of(spec)}({', '.join([*args, LANE])})"
        sig = ", ".join(params + (["ret_"] if spec.ret is not None else []))
        scalars = [p for p, t in zip(params, spec.argtypes, strict=True) if not is_array(t)]
        doc = (
            f"{spec.func.__module__}.{spec.func.__name__} on every lane of a block: each array with a last axis "
            f"of W lanes{', ' + ', '.join(scalars) + ' (W,)' if scalars else ''}"
            f"{', the results into ret_ (W,)' if spec.ret is not None else ''}."
        )
        stmt = f"ret_[{LANE}] = {call}" if spec.ret is not None else call
        return (
            f"@lanes\ndef {name}_block({sig}):\n    {doc!r}\n"
            f"    for {LANE} in range({first}.shape[-1]):\n        {stmt}\n"
        )

    def source(self) -> str:
        funcs = []
        k = 0
        while k < len(self.todo):  # breadth first from the roots: every function written is called
            funcs.append(self.function(self.todo[k]))
            k += 1
        funcs.reverse()  # callees before their callers, as in the C
        blocks = [self.block(name, s) for name, s in self.roots]
        mods = sorted(self.modules - {"vtolftc.base.elementary"})
        head = [
            f'"""The kernels in lane form, generated by vtolftc.flight.lanes from the package\'s source '
            f'(vtolftc {__version__}): do not edit.\n\nEach function names the kernel it is; see '
            'vtolftc.flight.lanes for the translation."""',
            "",
            "# ruff: noqa",
            "import math",
            "",
            "from .._jit import lanes, leaf",
            "from ..base import elementary as _elementary",
        ]
        for m in mods:
            pkg, _, last = m.rpartition(".")
            rel = ".." + pkg.removeprefix("vtolftc.") if pkg != "vtolftc" else ".."
            head.append(f"from {rel} import {last} as {_alias(m)}")
        return "\n".join(head) + "\n\n\n" + "\n\n\n".join(funcs + blocks) + "\n"


def with_elementary(kernel, _memo: dict | None = None):
    """The scalar ``kernel`` (a compiled function of the package) compiled again with the elementary
    functions of ``vtolftc.base.elementary`` for the C library's, and every kernel it calls likewise:
    the same source, not translated. A lane function is held to it bit for bit (``tests/test_lanes.py``)."""
    from numba import njit

    from ..base import elementary

    memo = {} if _memo is None else _memo
    if kernel in memo:
        return memo[kernel]
    shim = types.ModuleType("math_elementary")
    for name in dir(math):
        setattr(shim, name, getattr(elementary, name) if name in ELEMENTARY else getattr(math, name))
    py = kernel.py_func
    scope = dict(py.__globals__)
    scope["math"] = shim
    twin = types.FunctionType(py.__code__, scope, py.__name__, py.__defaults__, py.__closure__)
    options = {k: v for k, v in kernel.targetoptions.items() if k in ("inline", "error_model", "_nrt")}
    memo[kernel] = njit(**options)(twin)  # before its callees: a module's functions see each other
    for name, value in py.__globals__.items():
        f = getattr(value, "py_func", None) if hasattr(value, "targetoptions") else None
        if f is not None and f.__module__.startswith("vtolftc.") and f.__module__ != elementary.__name__:
            scope[name] = with_elementary(value, memo)
    return memo[kernel]


def _law(name: str):
    return next(law for law in registry.LAWS if law.name == name)


def closed_loop(packed: list, law: str, steps: int, h: float, kernels: str = "lanes") -> tuple[np.ndarray, np.ndarray]:
    """The law ``law`` and the plant of every packed run (``vtolftc.sim.packing.pack_run``), closed for
    ``steps`` steps of ``h``: the reference at t, the law on the exact state, its wrench applied as it
    is (no rotor stage, faults or wind), one RK4 step. The check and the measure of the lane form,
    not an engine: ``kernels`` is ``"lanes"`` (the runs as the lanes of one block), ``"twin"`` (each
    run alone through ``with_elementary``'s kernels) or ``"scalar"`` (each alone through the package's
    own). Returns the final states (N_X, runs) and the final law outputs (N_COUT, runs)."""
    w = len(packed)

    def lanes_of(get, shape=()):
        return np.ascontiguousarray(np.stack([get(p) for p in packed], axis=-1)) if get else np.zeros((*shape, w))

    x, ref, cveh, veh = (lanes_of(lambda p, a=a: getattr(p, a)) for a in ("x", "ref", "cveh", "veh"))
    cp, cs = lanes_of(lambda p: p.cp), lanes_of(lambda p: p.cs.copy())
    out, refout = lanes_of(None, (L.N_COUT,)), lanes_of(None, (L.N_REFOUT,))
    wk, vw = lanes_of(None, (4, 3, 3)), lanes_of(None, (5, 3))  # as the loop's scratch (sim.loop.make_scratch)
    sig, wrench, rotor = lanes_of(None, (3, L.N_CH)), lanes_of(None, (3, 4)), lanes_of(None, (3, L.MAX_ROTORS))
    ks, xs, r_work, dist = lanes_of(None, (4, L.N_X)), lanes_of(None, (L.N_X,)), lanes_of(None, (3, 3)), lanes_of(None, (6,))
    hs = np.full(w, h)
    if kernels == "lanes":
        from ..sim import lane_kernels as lk

        step = getattr(lk, f"{law}_step_block")
        for k in range(steps):
            t = np.full(w, k * h)
            lk.eval_reference_block(ref, t, refout)
            step(x, t, refout, cveh, cp, cs, hs, wk, vw, out)
            wrench[:, 0] = out[L.CO_T]
            wrench[:, 1:4] = out[L.CO_TAU : L.CO_TAU + 3]
            lk.rk4_step_block(x, hs, veh, sig, wrench, rotor, ks, xs, r_work, dist)
        return x, out
    if kernels not in ("twin", "scalar"):
        raise ValueError(f"kernels: {kernels!r} is not one of 'lanes', 'twin', 'scalar'")
    fs = (_law(law).step, references.eval_reference, dynamics.rk4_step)
    memo: dict = {}
    step, reference, rk4 = (with_elementary(f, memo) for f in fs) if kernels == "twin" else fs
    x, cs = np.ascontiguousarray(x.T), np.ascontiguousarray(cs.T)
    out = np.zeros((w, L.N_COUT))
    for j, p in enumerate(packed):
        ro, wr = np.zeros(L.N_REFOUT), np.zeros((3, 4))
        scratch = (np.zeros((4, 3, 3)), np.zeros((5, 3)), np.zeros((3, L.N_CH)), np.zeros((3, L.MAX_ROTORS)),
                   np.zeros((4, L.N_X)), np.zeros(L.N_X), np.zeros((3, 3)), np.zeros(6))  # fmt: skip
        wk1, vw1, sig1, rot1, ks1, xs1, rw1, d1 = scratch
        for k in range(steps):
            t = k * h
            reference(p.ref, t, ro)
            step(x[j], t, ro, p.cveh, p.cp, cs[j], h, wk1, vw1, out[j])
            wr[:, 0] = out[j, L.CO_T]
            wr[:, 1:4] = out[j, L.CO_TAU : L.CO_TAU + 3]
            rk4(x[j], h, p.veh, sig1, wr, rot1, ks1, xs1, rw1, d1)
    return np.ascontiguousarray(x.T), np.ascontiguousarray(out.T)


def generated() -> str:
    return LaneWriter(roots()).source()


def main() -> None:
    TARGET.write_text(generated())
    print(f"wrote {TARGET}")


if __name__ == "__main__":
    sys.exit(main())
