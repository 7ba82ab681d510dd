"""Signal expressions: a short expression in ``t`` parsed, safely (Python's ``ast``, no ``eval``),
into a sum of terms c, c*t, c*sin(a*t + b), c*cos(a*t + b), c*exp(a*t) (``parse_terms``); the
compiled evaluation of those terms is ``vtolftc.model.signals``, the loop's; ``evaluate_terms`` is NumPy's,
over a whole grid of times at once, for the checks of a scenario's signals before it flies.
"""

from __future__ import annotations

import ast
import functools
import math
import warnings

import numpy as np

from ..errors import ConfigError

TERM_CONST = 0
TERM_RAMP = 1
TERM_SIN = 2
TERM_COS = 3
TERM_EXP = 4

_FUNCS = {"sin": TERM_SIN, "cos": TERM_COS, "exp": TERM_EXP}
_CONSTS = {"pi": math.pi, "e": math.e}


class _NotASum(Exception):
    pass


def _combine(a: dict, b: dict, sign: float = 1.0) -> dict:
    out = dict(a)
    for k, v in b.items():
        out[k] = out.get(k, 0.0) + sign * v
    return out


def _constant_of(d: dict) -> float | None:
    if all(k == ("const",) for k in d):
        return d.get(("const",), 0.0)
    return None


MAX_EXPR_CHARS = (
    100_000  # an expression longer than this is refused before it is parsed (a 995-term harmonic sum is 17k)
)
MAX_DEPTH = 100  # nesting of calls, products and parentheses (a sum of any length is flat)


def _finite(x: float, what: str) -> float:
    if isinstance(x, complex):
        raise _NotASum(f"{what} that is not a real number")
    if not math.isfinite(x):
        raise _NotASum(f"{what} that is not finite")
    return x


def _arith(fn, what: str, *args) -> float:
    """``fn(*args)`` on constants, as a real finite float, or _NotASum naming ``what``."""
    try:
        return _finite(fn(*args), what)
    except OverflowError:
        raise _NotASum(f"{what} too large for a float") from None
    except ZeroDivisionError:
        raise _NotASum(f"{what} that divides by zero") from None


def _walk(node: ast.AST, depth: int = 0) -> dict:
    """Turn an expression node into {basis: coefficient}.

    Sums and chains of signs are walked without recursion, in order from the left, so a
    sum of any number of terms is legitimate; other nesting is limited to MAX_DEPTH.
    """
    if depth > MAX_DEPTH:
        raise _NotASum(f"an expression nested more than {MAX_DEPTH} levels deep")
    if isinstance(node, ast.Expression):
        return _walk(node.body, depth)
    if isinstance(node, ast.BinOp) and isinstance(node.op, (ast.Add, ast.Sub)) or isinstance(node, ast.UnaryOp):
        acc: dict = {}
        stack = [(node, 1.0)]
        while stack:
            n, s = stack.pop()
            if isinstance(n, ast.BinOp) and isinstance(n.op, (ast.Add, ast.Sub)):
                stack.append((n.right, s if isinstance(n.op, ast.Add) else -s))
                stack.append((n.left, s))  # popped first: left to right
            elif isinstance(n, ast.UnaryOp) and isinstance(n.op, (ast.USub, ast.UAdd)):
                stack.append((n.operand, -s if isinstance(n.op, ast.USub) else s))
            elif isinstance(n, ast.UnaryOp):
                raise _NotASum(f"operator {type(n.op).__name__}")
            else:
                acc = _combine(acc, _walk(n, depth + 1), s)
        return acc
    if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) and not isinstance(node.value, bool):
        return {("const",): _arith(float, "a number", node.value)}
    if isinstance(node, ast.Name):
        if node.id == "t":
            return {("t",): 1.0}
        if node.id in _CONSTS:
            return {("const",): _CONSTS[node.id]}
        raise _NotASum(f"unknown name '{node.id}' (only t, pi, e)")
    if isinstance(node, ast.BinOp):
        left, right = _walk(node.left, depth + 1), _walk(node.right, depth + 1)
        if isinstance(node.op, ast.Mult):
            cl, cr = _constant_of(left), _constant_of(right)
            if cl is not None:
                return {k: _arith(lambda a, b: a * b, "a product", cl, v) for k, v in right.items()}
            if cr is not None:
                return {k: _arith(lambda a, b: a * b, "a product", cr, v) for k, v in left.items()}
            raise _NotASum("a product of two time-varying factors")
        if isinstance(node.op, ast.Div):
            cr = _constant_of(right)
            if cr is None:
                raise _NotASum("division by a time-varying expression")
            if cr == 0.0:
                raise _NotASum("division by zero")
            return {k: _arith(lambda a, b: a / b, "a quotient", v, cr) for k, v in left.items()}
        if isinstance(node.op, ast.Pow):
            cl, cr = _constant_of(left), _constant_of(right)
            if cl is None or cr is None:
                raise _NotASum("a power of a time-varying expression")
            return {("const",): _arith(lambda a, b: a**b, "a power", cl, cr)}
        raise _NotASum(f"operator {type(node.op).__name__}")
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in _FUNCS:
        if len(node.args) != 1 or node.keywords:
            raise _NotASum(f"{node.func.id}() takes one argument")
        arg = _walk(node.args[0], depth + 1)
        if any(k not in (("const",), ("t",)) for k in arg):
            raise _NotASum(f"the argument of {node.func.id}() must be a*t + b")
        a = arg.get(("t",), 0.0)
        b = arg.get(("const",), 0.0)
        name = node.func.id
        if a == 0.0:
            fn = {"sin": math.sin, "cos": math.cos, "exp": math.exp}[name]
            return {("const",): _arith(fn, f"{name}() of a number", b)}
        if name == "exp":
            return {("exp", a): _arith(math.exp, "exp() of a number", b)}
        return {(name, a, b): 1.0}
    try:
        text = ast.unparse(node)
    except (RecursionError, ValueError):
        text = type(node).__name__
    raise _NotASum(f"'{text[:40]}'")


def _split_top_level(expr: str) -> list[tuple[float, str]]:
    """``expr`` cut at its top-level binary + and - into (sign, text) parts, left to right.

    A sign is binary where the text before it ends an operand (a digit, a name, '.', ')'), and not
    the sign of an exponent (``1e-5``).
    """
    parts, depth, start, sign = [], 0, 0, 1.0
    for i, ch in enumerate(expr):
        if ch == "(":
            depth += 1
        elif ch == ")":
            depth -= 1
        elif ch in "+-" and depth == 0 and i > start:
            before = expr[start:i].rstrip()
            if not before or not (before[-1].isalnum() or before[-1] in "._)"):
                continue  # a unary sign
            if before[-1] in "eE" and len(before) > 1 and (before[-2].isdigit() or before[-2] == "."):
                j = len(before) - 2
                while j >= 0 and (before[j].isdigit() or before[j] == "."):
                    j -= 1
                if j < 0 or not (before[j].isalnum() or before[j] == "_"):
                    continue  # the exponent of a number such as 1e-5
            parts.append((sign, expr[start:i]))
            sign, start = (1.0 if ch == "+" else -1.0), i + 1
    parts.append((sign, expr[start:]))
    return parts


def _parse(text: str) -> ast.Expression:
    with warnings.catch_warnings():  # Python's own compile warnings ("invalid decimal literal"): ours is the error
        warnings.simplefilter("ignore", SyntaxWarning)
        warnings.simplefilter("ignore", DeprecationWarning)
        return ast.parse(text, mode="eval")


@functools.lru_cache(maxsize=4096)
def _basis(expr: str) -> tuple:
    """``_parse_sum(expr)``'s items, kept: a campaign validates the same expressions in every run."""
    return tuple(_parse_sum(expr).items())


def _parse_sum(expr: str) -> dict:
    """The basis of ``expr``. Python's parser recurses on a long sum (it stops near 2,500 terms), so
    a sum it cannot parse whole is cut at its top-level signs and its parts are parsed one by one."""
    try:
        return _walk(_parse(expr))
    except RecursionError:
        parts = _split_top_level(expr)
        if len(parts) < 2:
            raise
    acc: dict = {}
    for sign, text in parts:
        acc = _combine(acc, _walk(_parse(text.strip())), sign)
    return acc


def parse_terms(expr: str | float | int, field: str) -> list[tuple[int, float, float, float]]:
    """Parse a signal expression into (kind, c, a, b) terms; raises ConfigError naming ``field``."""
    if isinstance(expr, bool) or not isinstance(expr, (str, int, float)):
        raise ConfigError(field, expr, "a number or an expression in t such as '0.4*sin(2*t + 0.2)'")
    if not isinstance(expr, str):
        value = float(expr)
        if not math.isfinite(value):
            raise ConfigError(field, expr, "a finite number")
        return [] if value == 0.0 else [(TERM_CONST, value, 0.0, 0.0)]
    if len(expr) > MAX_EXPR_CHARS:
        raise ConfigError(field, expr, f"an expression of at most {MAX_EXPR_CHARS:,} characters")
    try:
        basis = _basis(expr.strip())
    except (SyntaxError, ValueError):  # ValueError: a NUL byte in the text
        raise ConfigError(field, expr, "an expression in t such as '0.4*sin(2*t + 0.2) - 0.4*exp(-0.3*t)'") from None
    except (RecursionError, MemoryError):
        raise ConfigError(field, expr, f"an expression nested at most {MAX_DEPTH} levels deep") from None
    except _NotASum as exc:
        raise ConfigError(
            field,
            expr,
            f"a sum of c, c*t, c*sin(a*t+b), c*cos(a*t+b), c*exp(a*t+b) (found {exc})",
        ) from None
    terms = []
    for key, c in basis:
        if not all(math.isfinite(v) for v in (c, *key[1:])):
            raise ConfigError(field, expr, "an expression with finite coefficients")
        if c == 0.0:
            continue
        if key[0] == "const":
            terms.append((TERM_CONST, c, 0.0, 0.0))
        elif key[0] == "t":
            terms.append((TERM_RAMP, c, 0.0, 0.0))
        elif key[0] == "exp":
            terms.append((TERM_EXP, c, key[1], 0.0))
        else:
            terms.append((_FUNCS[key[0]], c, key[1], key[2]))
    return terms


def evaluate_terms(terms: list[tuple[int, float, float, float]], tau: np.ndarray) -> np.ndarray:
    """The sum of ``terms`` (``parse_terms``) at each of ``tau`` [s], by NumPy, every term over the whole grid at once.

    What ``vtolftc.scenario.validation`` checks a signal's range with over the horizon (thousands of times, and as
    fast with numba's JIT off). The loop evaluates the same terms with ``vtolftc.base.elementary``'s functions
    (``vtolftc.model.signals.eval_channels``); NumPy's may differ from those in the last bits (tested: within
    1e-13 of the terms' summed size). An ``exp`` that overflows is inf here, as there."""
    tau = np.asarray(tau, dtype=np.float64)
    acc = np.zeros_like(tau)
    with np.errstate(over="ignore", invalid="ignore"):
        for kind, c, a, b in terms:
            if kind == TERM_CONST:
                acc += c
            elif kind == TERM_RAMP:
                acc += c * tau
            elif kind == TERM_SIN:
                acc += c * np.sin(a * tau + b)
            elif kind == TERM_COS:
                acc += c * np.cos(a * tau + b)
            else:
                acc += c * np.exp(a * tau)
    return acc
