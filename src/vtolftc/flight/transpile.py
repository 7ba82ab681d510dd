"""The compiled kernels of a law, written out as C99: one source for both.

A law is written once, in the restricted Python its ``@kernel`` / ``@leaf`` functions are written in
(plain arrays, scalars, tuples, ``for ... in range``, ``math``); numba compiles it for the simulator and
this module translates the very same functions, with the same names, to C for a flight computer. So the
C cannot drift from the law that was tested: it is regenerated from it (``tests/test_flight.py`` checks
that the files in ``vtolftc/c`` are what this module writes today).

The translation, statement by statement:

* types are inferred as numba does, per call site: ``vt_real`` (float64, or float32 with ``VT_FLOAT``),
  ``int``, ``bool``, arrays (a pointer; a multi-dimensional scratch array's trailing sizes are known
  from its caller) and tuples (flat ``vt_real`` arrays; a function returning one writes it through a
  last pointer argument ``ret_``);
* a function called with two different argument types is written twice, the second with a suffix;
* an array argument the function never writes (nor any function it hands it to) is ``const``;
* a module constant becomes a macro named after its module: the records' fields are in
  ``vtolftc_records.h``, generated from ``vtolftc.base.records`` and each law's records, the others
  at the top of the file that uses them;
* ``math`` functions become the ``VT_`` macros of ``vtolftc.h`` (``sqrt`` or ``sqrtf`` by the
  precision), ``min``/``max``/``abs`` and Python's ``%`` small inline functions of the same header
  that keep Python's semantics;
* docstrings and comments are carried over as C comments, so the equation numbers the law cites stay
  beside the code they name.
"""

from __future__ import annotations

import ast
import inspect
import io
import math
import textwrap
import tokenize
import types

import numpy as np

from ..base import elementary

REAL, INT, BOOL = "r", "i", "b"
C_SCALAR = {REAL: "vt_real", INT: "int", BOOL: "bool"}
MATH = {
    "sqrt": "VT_SQRT", "tanh": "VT_TANH", "exp": "VT_EXP", "sin": "VT_SIN", "cos": "VT_COS", "tan": "VT_TAN",
    "asin": "VT_ASIN", "acos": "VT_ACOS", "atan": "VT_ATAN", "atan2": "VT_ATAN2", "copysign": "VT_COPYSIGN",
    "ceil": "VT_CEIL", "floor": "VT_FLOOR", "fabs": "VT_FABS", "log": "VT_LOG", "hypot": "VT_HYPOT",
    "pow": "VT_POW",
}  # fmt: skip
RESERVED = {
    "auto", "break", "case", "char", "const", "continue", "default", "do", "double", "else", "enum", "extern",
    "float", "for", "goto", "if", "inline", "int", "long", "register", "restrict", "return", "short", "signed",
    "sizeof", "static", "struct", "switch", "typedef", "union", "unsigned", "void", "volatile", "while", "bool",
    "true", "false", "y0", "y1", "yn", "j0", "j1", "jn", "gamma", "exp", "log", "sin", "cos", "tan", "sqrt",
    "abs", "div", "signal", "time", "index", "ret_",
}  # fmt: skip


class TranspileError(Exception):
    """Python the translation does not cover (the function and line are in the message)."""


# ---- types: "r" / "i" / "b", ("a", tail) an array whose trailing sizes are tail, ("t", elts) a tuple


def is_array(t) -> bool:
    return isinstance(t, tuple) and t[0] == "a"


def is_tuple(t) -> bool:
    return isinstance(t, tuple) and t[0] == "t"


def flat_size(t) -> int:
    return sum(flat_size(e) for e in t[1]) if is_tuple(t) else 1


def promote(a, b):
    if a == b:
        return a
    if a in (REAL, INT, BOOL) and b in (REAL, INT, BOOL):
        return REAL if REAL in (a, b) else INT
    if is_tuple(a) and is_tuple(b) and len(a[1]) == len(b[1]):
        return ("t", tuple(promote(x, y) for x, y in zip(a[1], b[1], strict=True)))
    raise TranspileError(f"types {a} and {b} do not go together")


def array_type(arr: np.ndarray):
    return ("a", tuple(arr.shape[1:]))


def literal(v) -> str:
    if isinstance(v, (bool, np.bool_)):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    v = float(v)
    if math.isnan(v):
        return "VT_NAN"
    if math.isinf(v):
        return "VT_INF" if v > 0 else "(-VT_INF)"
    return f"VT_R({v!r})"


def _kind(v):
    if isinstance(v, (bool, np.bool_)):
        return BOOL
    if isinstance(v, (int, np.integer)):
        return INT
    if isinstance(v, (float, np.floating)):
        return REAL
    return None


PREC = {"?:": 1, "||": 2, "&&": 3, "&": 5, "==": 6, "!=": 6, "<": 7, "<=": 7, ">": 7, ">=": 7, ">>": 8, "+": 9,
        "-": 9, "*": 10, "/": 10, "%": 10, "unary": 11, "atom": 12}  # fmt: skip
BINOPS = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/", ast.BitAnd: "&", ast.RShift: ">>"}
INT_ONLY = (ast.BitAnd, ast.RShift)  # of ints only (the elementary functions' k mod 4 and k // 2)
CMPOPS = {ast.Eq: "==", ast.NotEq: "!=", ast.Lt: "<", ast.LtE: "<=", ast.Gt: ">", ast.GtE: ">="}


def paren(code: tuple[str, int], least: int) -> str:
    s, p = code
    return f"({s})" if p < least else s


class Spec:
    """One C function: a Python kernel specialised to its argument types."""

    def __init__(self, tr: Transpiler, func, argtypes: tuple, cname: str):
        self.tr = tr
        self.func = func
        self.argtypes = argtypes
        self.cname = cname
        self.globals = func.__globals__
        src = textwrap.dedent(inspect.getsource(func))
        self.lines = src.splitlines()
        self.first_line = func.__code__.co_firstlineno
        tree = ast.parse(src)
        self.fdef = next(n for n in tree.body if isinstance(n, ast.FunctionDef))
        self.comments = _comments(src)
        self.params = [a.arg for a in self.fdef.args.args]
        if len(self.params) != len(argtypes):
            raise TranspileError(f"{func.__name__}: {len(argtypes)} arguments given, {len(self.params)} declared")
        self.env: dict[str, object] = dict(zip(self.params, argtypes, strict=True))
        self.cnames = {p: _safe(p) for p in self.params}
        self.written: set[str] = set()  # array parameters written, directly or by a callee
        self.alias: dict[str, set[str]] = {}  # a local view -> the parameters it views
        self.ret = None
        self.tmp = 0
        self.temps: list[tuple[str, int]] = []
        self.body = self.fdef.body
        self.loaded = {n.id for n in ast.walk(self.fdef) if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Load)}
        if self.body and isinstance(self.body[0], ast.Expr) and isinstance(self.body[0].value, ast.Constant):
            self.doc = self.body[0].value.value
            self.body = self.body[1:]
        else:
            self.doc = ""
        for _ in range(3):  # the locals' types, to a fixed point (an int that later holds a real is a real)
            self._infer(self.body)
        self.code = self._block(self.body, 1)

    # ---- inference ------------------------------------------------------------------------
    def err(self, node, what: str) -> TranspileError:
        line = self.first_line + getattr(node, "lineno", 1) - 1
        return TranspileError(f"{self.func.__module__}.{self.func.__name__}, line {line}: {what}")

    def bind(self, name: str, t) -> None:
        if name in self.params:
            if self.env[name] != t and not (self.env[name] in (REAL, INT) and t in (REAL, INT)):
                raise TranspileError(f"{self.func.__name__}: argument {name} is assigned another type")
            return
        old = self.env.get(name)
        try:
            self.env[name] = t if old is None else promote(old, t) if not is_array(t) else t
        except TranspileError as exc:
            raise TranspileError(f"{self.func.__module__}.{self.func.__name__}: {name}: {exc}") from None
        self.cnames.setdefault(name, _safe(name))

    def _infer(self, body) -> None:
        for st in body:
            if isinstance(st, ast.Assign):
                t = self.type_of(st.value)
                for tg in st.targets:
                    self._bind_target(tg, t, st.value)
            elif isinstance(st, ast.AugAssign):
                if isinstance(st.target, ast.Name):
                    self.bind(st.target.id, promote(self.type_of(st.target), self.type_of(st.value)))
            elif isinstance(st, ast.For):
                if not (isinstance(st.target, ast.Name) and _is_range(st.iter)):
                    raise self.err(st, "only 'for NAME in range(...)' loops are translated")
                self.bind(st.target.id, INT)
                self.loaded.add(st.target.id)  # a loop counter is declared even where the body does not read it
                self._infer(st.body)
            elif isinstance(st, ast.If):
                self._infer(st.body)
                self._infer(st.orelse)
            elif isinstance(st, ast.Return) and st.value is not None:
                t = self.type_of(st.value)
                self.ret = t if self.ret is None else promote(self.ret, t)

    def _bind_target(self, tg, t, value) -> None:
        if isinstance(tg, ast.Name):
            self.bind(tg.id, t)
            if is_array(t):
                self.alias[tg.id] = self._roots(value)
        elif isinstance(tg, ast.Tuple):
            if not is_tuple(t) or len(t[1]) != len(tg.elts):
                raise self.err(tg, "unpacking needs a tuple of as many values")
            for sub, et, sv in zip(tg.elts, t[1], _tuple_values(value, len(tg.elts)), strict=True):
                self._bind_target(sub, et, sv)
        elif not isinstance(tg, ast.Subscript):
            raise self.err(tg, f"cannot assign to {type(tg).__name__}")

    def _roots(self, e) -> set[str]:
        while isinstance(e, ast.Subscript):
            e = e.value
        if isinstance(e, ast.Name):
            return self.alias.get(e.id, {e.id}) if e.id not in self.params else {e.id}
        return set()

    def math_function(self, f) -> str | None:
        """The name of the ``math`` function a call's ``f`` names, or None: ``math.X``, or
        ``elementary.X`` for X of ``elementary.STANDS_FOR`` (the C calls ``VT_X`` for either: in a double
        build the same elementary function, translated, in a float build the C library's)."""
        if not isinstance(f, ast.Attribute):
            return None
        base = self.glob(f.value)
        if base is math or (base is elementary and f.attr in elementary.STANDS_FOR):
            return f.attr
        return None

    def bit_function(self, f) -> str | None:
        """The C name of the function on a float's bits (``elementary.BIT_FUNCTIONS``) that a call inside
        the elementary module names, or None: the C writes those two by hand (vtolftc_internal.h)."""
        if isinstance(f, ast.Name) and self.func.__module__ == elementary.__name__:
            return elementary.BIT_FUNCTIONS.get(f.id)
        return None

    def glob(self, node):
        """The value of a global name or a module attribute (math.pi, L.X_P), or None."""
        if isinstance(node, ast.Name):
            return self.globals.get(node.id, __builtins__.get(node.id) if isinstance(__builtins__, dict) else None)
        if isinstance(node, ast.Attribute):
            base = self.glob(node.value)
            if isinstance(base, types.ModuleType):
                return getattr(base, node.attr, None)
        return None

    def type_of(self, e):
        if isinstance(e, ast.Constant):
            k = _kind(e.value)
            if k is None:
                raise self.err(e, f"constant {e.value!r}")
            return k
        if isinstance(e, ast.Name):
            if e.id in self.env:
                return self.env[e.id]
            k = _kind(self.glob(e))
            if k is None:
                raise self.err(e, f"name {e.id!r} is neither a local nor a numeric constant")
            return k
        if isinstance(e, ast.Attribute):
            k = _kind(self.glob(e))
            if k is None:
                raise self.err(e, f"{ast.unparse(e)} is not a numeric constant")
            return k
        if isinstance(e, ast.BinOp):
            a, b = self.type_of(e.left), self.type_of(e.right)
            if isinstance(e.op, ast.Div):
                return REAL
            if isinstance(e.op, ast.Pow):
                return REAL
            if isinstance(e.op, INT_ONLY) and not (a in (INT, BOOL) and b in (INT, BOOL)):
                raise self.err(e, f"operator {type(e.op).__name__} of a float")
            return INT if a in (INT, BOOL) and b in (INT, BOOL) else REAL
        if isinstance(e, ast.UnaryOp):
            return BOOL if isinstance(e.op, ast.Not) else self.type_of(e.operand)
        if isinstance(e, (ast.BoolOp, ast.Compare)):
            return BOOL
        if isinstance(e, ast.IfExp):
            return promote(self.type_of(e.body), self.type_of(e.orelse))
        if isinstance(e, ast.Tuple):
            return ("t", tuple(self.type_of(x) for x in e.elts))
        if isinstance(e, ast.Subscript):
            return self._subscript_type(e)
        if isinstance(e, ast.Call):
            return self._call_type(e)
        raise self.err(e, f"expression {type(e).__name__} ({ast.unparse(e)})")

    def _subscript_type(self, e):
        vt = self.type_of(e.value)
        idx = e.slice
        if is_tuple(vt):
            if isinstance(idx, ast.Constant):
                return vt[1][idx.value]
            elts = set(vt[1])
            if len(elts) != 1:
                raise self.err(e, "a tuple of mixed types indexed by a variable")
            return vt[1][0]
        if not is_array(vt):
            raise self.err(e, f"subscript of {vt}")
        tail = vt[1]
        if isinstance(idx, ast.Slice):
            if tail:
                raise self.err(e, "a slice of a multi-dimensional array")
            return vt
        if isinstance(idx, ast.Tuple) and any(isinstance(i, ast.Slice) for i in idx.elts):
            return self._sliced_type(e, idx.elts, tail)
        n = len(idx.elts) if isinstance(idx, ast.Tuple) else 1
        if n > len(tail) + 1:
            raise self.err(e, "too many indices")
        return REAL if n == len(tail) + 1 else ("a", tail[n:])

    def _sliced_type(self, e, ids, tail):
        """The type of ``a[i, j:k, ...]``: an array of the sliced dimensions and those not indexed (the
        sizes after its first must be known). Written in lane form only (``vtolftc.flight.lanes``): the
        C has no such views."""
        dims = [None, *tail]
        if len(ids) > len(dims):
            raise self.err(e, "too many indices")
        full = [i.lower is None and i.upper is None and i.step is None for i in ids if isinstance(i, ast.Slice)]
        sliced = [d for i, d in zip(ids, dims, strict=False) if isinstance(i, ast.Slice)]
        kept = [d if f else None for d, f in zip(sliced, full, strict=True)] + dims[len(ids) :]
        rest = kept[1:]
        if any(d is None for d in rest):
            raise self.err(e, "a view whose trailing sizes are not known")
        return ("a", tuple(rest))

    def _call_type(self, e):
        f = e.func
        name = f.attr if isinstance(f, ast.Attribute) else f.id if isinstance(f, ast.Name) else None
        obj = self.glob(f)
        if obj is math.isnan or obj is math.isfinite or obj is math.isinf:
            return BOOL
        if self.bit_function(f) is not None:
            return REAL if f.id == "_pow2" else INT
        if obj is elementary.angle:
            return REAL
        if self.math_function(f) is not None:
            if name not in MATH:
                raise self.err(e, f"math.{name}")
            return REAL
        if obj is int:
            return INT
        if obj is float:
            return REAL
        if obj is bool:
            return BOOL
        if obj in (min, max):
            t = self.type_of(e.args[0])
            for a in e.args[1:]:
                t = promote(t, self.type_of(a))
            return t
        if obj is abs:
            return self.type_of(e.args[0])
        if python_function(obj) is not None:
            spec = self.tr.spec(python_function(obj), tuple(self.type_of(a) for a in e.args))
            return spec.ret
        raise self.err(e, f"call of {ast.unparse(f)}")

    # ---- emission -------------------------------------------------------------------------
    def new_temp(self, size: int) -> str:
        self.tmp += 1
        name = f"t{self.tmp}_"
        self.temps.append((name, size))
        return name

    def expr(self, e, pre: list[str]) -> tuple[str, int]:
        """C text of a scalar or array expression and its precedence; statements it needs first go to ``pre``."""
        if isinstance(e, ast.Constant):
            return literal(e.value), PREC["atom"]
        if isinstance(e, ast.Name):
            if e.id in self.env:
                return self.cnames[e.id], PREC["atom"]
            return self.tr.constant(self.func, e.id, self.glob(e)), PREC["atom"]
        if isinstance(e, ast.Attribute):
            v = self.glob(e)
            base = self.glob(e.value)
            if base is math or base is np:
                return literal(v), PREC["atom"]
            return self.tr.constant(base, e.attr, v), PREC["atom"]
        if isinstance(e, ast.BinOp):
            return self._binop(e, pre)
        if isinstance(e, ast.UnaryOp):
            if isinstance(e.op, ast.Not):
                return "!" + paren(self.expr(e.operand, pre), PREC["unary"]), PREC["unary"]
            if isinstance(e.op, ast.USub):
                return "-" + paren(self.expr(e.operand, pre), PREC["unary"] + 1), PREC["unary"]
            if isinstance(e.op, ast.UAdd):
                return self.expr(e.operand, pre)
        if isinstance(e, ast.BoolOp):
            op = "&&" if isinstance(e.op, ast.And) else "||"
            parts = [
                paren(self.expr(v, pre), PREC["atom"] if isinstance(v, ast.BoolOp) else PREC[op] + 1) for v in e.values
            ]
            return f" {op} ".join(parts), PREC[op]
        if isinstance(e, ast.Compare):
            parts = []
            left = e.left
            for op, right in zip(e.ops, e.comparators, strict=True):
                c = CMPOPS.get(type(op))
                if c is None:
                    raise self.err(e, f"comparison {type(op).__name__}")
                parts.append(
                    f"{paren(self.expr(left, pre), PREC[c] + 1)} {c} {paren(self.expr(right, pre), PREC[c] + 1)}"
                )
                left = right
            if len(parts) == 1:
                return parts[0], PREC["<"]
            return " && ".join(f"({p})" for p in parts), PREC["&&"]
        if isinstance(e, ast.IfExp):
            t = self.type_of(e)
            c = paren(self.expr(e.test, pre), PREC["?:"] + 1)
            a = self._cast(self.expr(e.body, pre), self.type_of(e.body), t, PREC["?:"] + 1)
            b = self._cast(self.expr(e.orelse, pre), self.type_of(e.orelse), t, PREC["?:"])
            return f"{c} ? {a} : {b}", PREC["?:"]
        if isinstance(e, ast.Subscript):
            return self._subscript(e, pre)
        if isinstance(e, ast.Call):
            return self._call(e, pre)
        raise self.err(e, f"expression {ast.unparse(e)}")

    def _cast(self, code, frm, to, least) -> str:
        if frm == to or to != REAL or frm == REAL:
            return paren(code, least)
        return f"(vt_real){paren(code, PREC['unary'])}"

    def _binop(self, e, pre):
        lt, rt = self.type_of(e.left), self.type_of(e.right)
        if isinstance(e.op, ast.Pow):
            if isinstance(e.right, ast.Constant) and e.right.value == 2:
                a = paren(self.expr(e.left, pre), PREC["atom"])
                return f"{a} * {a}", PREC["*"]
            return f"VT_POW({self.expr(e.left, pre)[0]}, {self.expr(e.right, pre)[0]})", PREC["atom"]
        if isinstance(e.op, ast.Mod):
            fn = "vt_imod" if self.type_of(e) == INT else "vt_mod"
            return f"{fn}({self.expr(e.left, pre)[0]}, {self.expr(e.right, pre)[0]})", PREC["atom"]
        if isinstance(e.op, ast.FloorDiv):
            if self.type_of(e) == INT:
                return f"vt_ifloordiv({self.expr(e.left, pre)[0]}, {self.expr(e.right, pre)[0]})", PREC["atom"]
            return f"VT_FLOOR({self.expr(e.left, pre)[0]} / {self.expr(e.right, pre)[0]})", PREC["atom"]
        op = BINOPS.get(type(e.op))
        if op is None:
            raise self.err(e, f"operator {type(e.op).__name__}")
        p = PREC[op]
        a = self.expr(e.left, pre)
        b = self.expr(e.right, pre)
        if op == "/" and lt in (INT, BOOL) and rt in (INT, BOOL):
            return f"(vt_real){paren(a, PREC['unary'])} / {paren(b, p + 1)}", p
        if op in ("&", ">>"):  # arithmetic in their operands parenthesised, as the compilers ask (-Wparentheses)
            return f"{paren(a, PREC['unary'])} {op} {paren(b, PREC['unary'])}", p
        return f"{paren(a, p)} {op} {paren(b, p + 1)}", p

    def _subscript(self, e, pre):
        vt = self.type_of(e.value)
        idx = e.slice
        if is_tuple(vt):
            parts = self.tuple_parts(e.value, pre)
            if isinstance(idx, ast.Constant):
                off = sum(flat_size(x) for x in vt[1][: idx.value])
                return parts[off], PREC["atom"]
            base = self._tuple_array(e.value, parts, pre)
            return f"{base}[{self.expr(idx, pre)[0]}]", PREC["atom"]
        base = paren(self.expr(e.value, pre), PREC["atom"])
        tail = vt[1]
        if isinstance(idx, ast.Slice):
            if idx.lower is None:
                return base, PREC["atom"]
            return f"{base} + {paren(self.expr(idx.lower, pre), PREC['+'] + 1)}", PREC["+"]
        ids = list(idx.elts) if isinstance(idx, ast.Tuple) else [idx]
        for i in ids:
            if self.type_of(i) not in (INT, BOOL):
                raise self.err(e, f"index {ast.unparse(i)} is not an integer")
        dims = list(tail)
        shape = [None, *dims]  # the sizes below each index: the stride of index k is the product of shape[k + 1:]
        strides = [int(np.prod(shape[k + 1 : len(ids)] or [1])) for k in range(len(ids))]
        rest = dims[len(ids) - 1 :] if len(ids) <= len(dims) else []
        stride = int(np.prod(rest)) if rest else 1
        const = 0
        terms = []
        for i, st in zip(ids, strides, strict=True):
            if isinstance(i, ast.Constant) and isinstance(i.value, int):
                const += i.value * st * stride
                continue
            code = self.expr(i, pre)
            total = st * stride
            terms.append(code[0] if total == 1 else f"{paren(code, PREC['*'])} * {total}")
        if const or not terms:
            terms.append(str(const))
        off = " + ".join(terms)
        if len(ids) == len(dims) + 1:
            return f"{base}[{off}]", PREC["atom"]
        return (
            (base, PREC["atom"])
            if off == "0"
            else (f"{base} + {off}" if len(terms) == 1 else f"{base} + ({off})", PREC["+"])
        )

    def _tuple_array(self, e, parts, pre) -> str:
        """A tuple value as a C array (a tuple local is one already)."""
        if isinstance(e, ast.Name) and e.id in self.env:
            return self.cnames[e.id]
        t = self.new_temp(len(parts))
        for k, p in enumerate(parts):
            pre.append(f"{t}[{k}] = {p};")
        return t

    def tuple_parts(self, e, pre) -> list[str]:
        """The flattened scalars of a tuple-valued expression, as C text."""
        t = self.type_of(e)
        if isinstance(e, ast.Tuple):
            out = []
            for x in e.elts:
                xt = self.type_of(x)
                out += self.tuple_parts(x, pre) if is_tuple(xt) else [self.expr(x, pre)[0]]
            return out
        if isinstance(e, ast.Name) and e.id in self.env:
            return [f"{self.cnames[e.id]}[{k}]" for k in range(flat_size(t))]
        if isinstance(e, ast.Call):
            tmp = self.new_temp(flat_size(t))
            pre.append(self._call(e, pre, ret=tmp)[0] + ";")
            return [f"{tmp}[{k}]" for k in range(flat_size(t))]
        if isinstance(e, ast.Subscript) and isinstance(e.slice, ast.Constant):
            vt = self.type_of(e.value)
            parts = self.tuple_parts(e.value, pre)
            off = sum(flat_size(x) for x in vt[1][: e.slice.value])
            return parts[off : off + flat_size(t)]
        raise self.err(e, f"tuple value {ast.unparse(e)}")

    def _call(self, e, pre, ret: str | None = None):
        f = e.func
        obj = self.glob(f)
        args = e.args
        if self.math_function(f) is not None:
            if f.attr in ("isnan", "isfinite", "isinf"):
                return f"{f.attr}({self.expr(args[0], pre)[0]})", PREC["atom"]
            a = ", ".join(self._cast(self.expr(x, pre), self.type_of(x), REAL, 0) for x in args)
            if self.func.__module__ == elementary.__name__:  # their own fallbacks: the C library's double
                return f"{f.attr}({a})", PREC["atom"]
            return f"{MATH[f.attr]}({a})", PREC["atom"]
        if self.bit_function(f) is not None:
            return f"{self.bit_function(f)}({self.expr(args[0], pre)[0]})", PREC["atom"]
        if obj is elementary.angle:  # one translation, in vtolftc_elementary.c (vtolftc_internal.h: VT_ANGLE)
            return f"VT_ANGLE({self._cast(self.expr(args[0], pre), self.type_of(args[0]), REAL, 0)})", PREC["atom"]
        if obj is int:
            at = self.type_of(args[0])
            code = self.expr(args[0], pre)
            return (paren(code, 0), code[1]) if at == INT else (f"(int){paren(code, PREC['unary'])}", PREC["unary"])
        if obj is float:
            return f"(vt_real){paren(self.expr(args[0], pre), PREC['unary'])}", PREC["unary"]
        if obj is bool:
            return f"({self.expr(args[0], pre)[0]} != 0)", PREC["atom"]
        if obj in (min, max):
            t = self.type_of(e)
            fn = ("vt_min" if obj is min else "vt_max") if t == REAL else ("vt_imin" if obj is min else "vt_imax")
            code = self._cast(self.expr(args[0], pre), self.type_of(args[0]), t, 0)
            for a in args[1:]:
                code = f"{fn}({code}, {self._cast(self.expr(a, pre), self.type_of(a), t, 0)})"
            return code, PREC["atom"]
        if obj is abs:
            fn = "VT_FABS" if self.type_of(args[0]) == REAL else "vt_iabs"
            return f"{fn}({self.expr(args[0], pre)[0]})", PREC["atom"]
        if python_function(obj) is not None:
            argtypes = tuple(self.type_of(a) for a in args)
            spec = self.tr.spec(python_function(obj), argtypes)
            cargs = []
            for a, at, pname in zip(args, argtypes, spec.params, strict=True):
                if is_tuple(at):
                    cargs.append(self._tuple_array(a, self.tuple_parts(a, pre), pre))
                elif is_array(at):
                    cargs.append(self.expr(a, pre)[0])
                    if pname in spec.written:
                        self.written |= self._roots(a) & set(self.params)
                        for local in self._roots(a) - set(self.params):
                            self.written |= self.alias.get(local, set()) & set(self.params)
                else:
                    cargs.append(self._cast(self.expr(a, pre), at, spec.argtypes[len(cargs)], 0))
            if is_tuple(spec.ret):
                if ret is None:
                    ret = self.new_temp(flat_size(spec.ret))
                    pre.append(f"{spec.cname}({', '.join(cargs + [ret])});")
                    return ret, PREC["atom"]
                cargs.append(ret)
            return f"{spec.cname}({', '.join(cargs)})", PREC["atom"]
        raise self.err(e, f"call of {ast.unparse(f)}")

    # ---- statements ------------------------------------------------------------------------
    def _block(self, body, depth: int) -> list[str]:
        out: list[str] = []
        for st in body:
            out += self._stmt(st, depth)
        return out

    def _comment(self, st, depth: int) -> list[str]:
        text = self.comments.pop(st.lineno, None)
        return [] if text is None else ["    " * depth + f"/* {text} */"]

    def _mark_store(self, tg) -> None:
        roots = self._roots(tg)
        self.written |= roots & set(self.params)
        for local in roots - set(self.params):
            self.written |= self.alias.get(local, set()) & set(self.params)

    def _stmt(self, st, depth: int) -> list[str]:
        ind = "    " * depth
        out = self._comment(st, depth)
        pre: list[str] = []
        if isinstance(st, ast.Expr):
            if isinstance(st.value, ast.Constant):
                return out
            code = self.expr(st.value, pre)[0]
            body = [code + ";"] if not (is_tuple(self.type_of(st.value))) else []
            return out + [ind + s for s in pre + body]
        if isinstance(st, ast.Assign):
            lines: list[str] = []
            for tg in st.targets:
                lines += self._assign(tg, st.value, pre)
            return out + [ind + s for s in pre + lines]
        if isinstance(st, ast.AugAssign):
            op = BINOPS.get(type(st.op))
            if isinstance(st.target, ast.Subscript):
                self._mark_store(st.target)
            tgt = self.expr(st.target, pre)[0]
            if op is None:
                val = self.expr(ast.BinOp(st.target, st.op, st.value), pre)[0]
                return out + [ind + s for s in pre + [f"{tgt} = {val};"]]
            val = self._cast(self.expr(st.value, pre), self.type_of(st.value), self.type_of(st.target), 0)
            return out + [ind + s for s in pre + [f"{tgt} {op}= {val};"]]
        if isinstance(st, ast.For):
            var = self.cnames[st.target.id]
            a = [self.expr(x, pre)[0] for x in st.iter.args]
            start, stop, step = (
                ("0", a[0], 1) if len(a) == 1 else (a[0], a[1], 1) if len(a) == 2 else (a[0], a[1], None)
            )
            if step is None:
                sv = st.iter.args[2]
                if isinstance(sv, ast.UnaryOp) and isinstance(sv.op, ast.USub) and isinstance(sv.operand, ast.Constant):
                    step = -sv.operand.value
                elif isinstance(sv, ast.Constant):
                    step = sv.value
                else:
                    raise self.err(st, "a range step that is not a constant")
            cmp = "<" if step > 0 else ">"
            inc = f"++{var}" if step == 1 else f"--{var}" if step == -1 else f"{var} += {step}"
            head = f"for ({var} = {start}; {var} {cmp} {stop}; {inc}) {{"
            return out + [ind + s for s in pre] + [ind + head] + self._block(st.body, depth + 1) + [ind + "}"]
        if isinstance(st, ast.If):
            cond = self.expr(st.test, pre)[0]
            lines = [ind + s for s in pre] + [ind + f"if ({cond}) {{"] + self._block(st.body, depth + 1)
            orelse = st.orelse
            while len(orelse) == 1 and isinstance(orelse[0], ast.If) and not self._has_pre(orelse[0].test):
                e = orelse[0]
                lines += self._comment(e, depth)
                lines += [ind + f"}} else if ({self.expr(e.test, [])[0]}) {{"] + self._block(e.body, depth + 1)
                orelse = e.orelse
            if orelse:
                lines += [ind + "} else {"] + self._block(orelse, depth + 1)
            return out + lines + [ind + "}"]
        if isinstance(st, ast.Return):
            if st.value is None:
                return out + [ind + "return;"]
            if is_tuple(self.ret):
                parts = self.tuple_parts(st.value, pre)
                return out + [ind + s for s in pre + [f"ret_[{k}] = {p};" for k, p in enumerate(parts)] + ["return;"]]
            val = self._cast(self.expr(st.value, pre), self.type_of(st.value), self.ret, 0)
            return out + [ind + s for s in pre + [f"return {val};"]]
        if isinstance(st, ast.Continue):
            return out + [ind + "continue;"]
        if isinstance(st, ast.Break):
            return out + [ind + "break;"]
        if isinstance(st, ast.Pass):
            return out
        raise self.err(st, f"statement {type(st).__name__}")

    def _has_pre(self, e) -> bool:
        pre: list[str] = []
        self.expr(e, pre)
        return bool(pre)

    def _assign(self, tg, value, pre) -> list[str]:
        t = self.type_of(value)
        if isinstance(tg, ast.Tuple):
            names = {n.id for x in tg.elts for n in ast.walk(x) if isinstance(n, ast.Name)}
            used = {n.id for n in ast.walk(value) if isinstance(n, ast.Name)}
            if isinstance(value, ast.Tuple) and not names & used:
                lines = []
                for x, v in zip(tg.elts, value.elts, strict=True):
                    lines += self._assign(x, v, pre)
                return lines
            parts = self.tuple_parts(value, pre)
            if isinstance(value, ast.Tuple):  # a swap: through a temporary
                tmp = self.new_temp(len(parts))
                pre += [f"{tmp}[{k}] = {p};" for k, p in enumerate(parts)]
                parts = [f"{tmp}[{k}]" for k in range(len(parts))]
            lines = []
            k = 0
            for x, et in zip(tg.elts, t[1], strict=True):
                n = flat_size(et)
                lines += self._assign_parts(x, et, parts[k : k + n])
                k += n
            return lines
        if is_tuple(t):
            parts = self.tuple_parts(value, pre)
            if isinstance(tg, ast.Name) and tg.id in {n.id for n in ast.walk(value) if isinstance(n, ast.Name)}:
                tmp = self.new_temp(len(parts))
                pre += [f"{tmp}[{k}] = {p};" for k, p in enumerate(parts)]
                parts = [f"{tmp}[{k}]" for k in range(len(parts))]
            return self._assign_parts(tg, t, parts)
        if isinstance(tg, ast.Subscript):
            self._mark_store(tg)
        elif tg.id not in self.loaded:  # a value never read: only what computing it does
            code = self.expr(value, pre)[0]
            return [f"(void){code};"] if any(isinstance(n, ast.Call) for n in ast.walk(value)) else []
        tt = self.type_of(tg)
        return [f"{self.expr(tg, pre)[0]} = {self._cast(self.expr(value, pre), t, tt, 0)};"]

    def _assign_parts(self, tg, t, parts) -> list[str]:
        if isinstance(tg, ast.Name) and tg.id not in self.loaded:
            return []  # a value never read (its computation, if any, is in the statements before)
        if is_tuple(t):
            if not isinstance(tg, ast.Name):
                raise self.err(tg, "a tuple assigned to something other than a name")
            c = self.cnames[tg.id]
            return [f"{c}[{k}] = {p};" for k, p in enumerate(parts)]
        pre: list[str] = []
        if isinstance(tg, ast.Subscript):
            self._mark_store(tg)
        code = self.expr(tg, pre)[0]
        tt = self.type_of(tg)
        val = parts[0] if tt == REAL else f"({C_SCALAR[tt]}){parts[0]}"
        return pre + [f"{code} = {val};"]

    # ---- the function as C ------------------------------------------------------------------
    def signature(self) -> str:
        args = []
        for p, t in zip(self.params, self.argtypes, strict=True):
            c = self.cnames[p]
            if is_array(t) or is_tuple(t):
                const = "" if (p in self.written and not is_tuple(t)) else "const "
                args.append(f"{const}vt_real *{c}")
            else:
                args.append(f"{C_SCALAR[t]} {c}")
        ret = "void"
        if is_tuple(self.ret):
            args.append("vt_real *ret_")
        elif self.ret is not None:
            ret = C_SCALAR[self.ret]
        return f"static {ret} {self.cname}({', '.join(args) or 'void'})"

    def c_text(self) -> str:
        out = []
        doc = _c_comment(self.doc, f"{self.func.__module__}.{self.func.__name__}")
        out += doc
        out.append(self.signature() + " {")
        decls = []
        for name, t in self.env.items():
            if name in self.params:
                continue
            c = self.cnames[name]
            if name not in self.loaded:
                continue
            if is_array(t):
                roots = self.alias.get(name, set())
                const = "" if (roots & self.written) or not roots <= set(self.params) else "const "
                decls.append(f"{const}vt_real *{c};")
            elif is_tuple(t):
                decls.append(f"vt_real {c}[{flat_size(t)}];")
            else:
                decls.append(f"{C_SCALAR[t]} {c};")
        decls += [f"vt_real {n}[{s}];" for n, s in self.temps]
        decls += [f"(void){self.cnames[p]};" for p in self.params if p not in self.loaded]
        out += ["    " + d for d in decls]
        out += self.code
        out.append("}")
        return "\n".join(out) + "\n"


def python_function(obj):
    """The Python function of a compiled kernel (numba's ``py_func``), or a plain Python function itself."""
    f = getattr(obj, "py_func", None)
    if f is not None:
        return f
    return obj if isinstance(obj, types.FunctionType) else None


def _is_range(e) -> bool:
    return isinstance(e, ast.Call) and isinstance(e.func, ast.Name) and e.func.id == "range"


def _tuple_values(value, n):
    return list(value.elts) if isinstance(value, ast.Tuple) else [None] * n


def _safe(name: str) -> str:
    if name == "_":
        return "i_"
    return name + "_" if name in RESERVED else name


def _comments(src: str) -> dict[int, str]:
    """The ``#`` comments of a function's source by line (the code they stand beside or above)."""
    out: dict[int, str] = {}
    pending: list[str] = []
    for tok in tokenize.generate_tokens(io.StringIO(src).readline):
        if tok.type == tokenize.COMMENT:
            text = tok.string.lstrip("#").strip().replace("*/", "* /")
            if "fmt:" in text or "noqa" in text:
                continue
            if tok.line.strip().startswith("#"):
                pending.append(text)
            else:
                out[tok.start[0]] = " ".join([*pending, text]) if pending else text
                pending = []
        elif tok.type not in (tokenize.NL, tokenize.NEWLINE, tokenize.INDENT, tokenize.DEDENT) and pending:
            out[tok.start[0]] = " ".join(pending)
            pending = []
    return out


def _c_comment(doc: str, where: str) -> list[str]:
    text = inspect.cleandoc(doc).replace("*/", "* /") if doc else ""
    lines = [f"/* {where}"] + ([" *"] + [(" * " + ln).rstrip() for ln in text.splitlines()] if text else [])
    return lines + [" */"]


class Transpiler:
    """Translates the kernels reached from the roots it is given (``spec``) and the constants they read."""

    spec_class = Spec  # what ``spec`` makes: a C function (``vtolftc.flight.lanes`` infers the types only)

    def __init__(self, module_names: dict | None = None):
        self.specs: dict[tuple, Spec] = {}
        self.order: list[Spec] = []  # callees before their callers
        self.names: dict[str, object] = {}
        self.constants: dict[str, tuple[str, str]] = {}  # macro -> (C value, where it comes from)
        self.module_names = module_names or {}

    def spec(self, func, argtypes: tuple, cname: str | None = None) -> Spec:
        key = (func, argtypes)
        if key in self.specs:
            return self.specs[key]
        base = cname or func.__name__.lstrip("_")
        name = base
        k = 2
        while name in self.names:  # another function of the same name, or this one with other types
            name = f"{base}_{k}"
            k += 1
        self.names[name] = func
        s = self.spec_class(self, func, argtypes, "vt_" + name if not name.startswith("vt_") else name)
        self.specs[key] = s
        self.order.append(s)
        return s

    def module_tag(self, module: str) -> str:
        return self.module_names.get(module, module.rsplit(".", 1)[-1].upper())

    def constant(self, owner, name: str, value) -> str:
        """The macro a module constant is read through (``owner``: the function or module it belongs to)."""
        module = owner.__name__ if isinstance(owner, types.ModuleType) else owner.__module__
        if _kind(value) is None:
            raise TranspileError(f"{module}.{name} is not a numeric constant")
        tag = self.module_tag(module)
        macro = f"VT_{tag}_{name.lstrip('_')}" if tag else f"VT_{name.lstrip('_')}"
        self.constants[macro] = (literal(value), f"{module}.{name}")
        return macro

    def functions_c(self) -> str:
        """Every function translated, callees first, each specialised once."""
        return "\n".join(s.c_text() for s in self.order)
