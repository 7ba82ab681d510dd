"""Property tests of the expression parser (seeded, no extra dependency).

* Random valid sums of c, c*t, c*sin(a*t+b), c*cos(a*t+b), c*exp(a*t+b), written with random
  spacing, parentheses, signs and constant factors, evaluate like Python's ``math``.
* Random garbage made of the grammar's own tokens and others gives either a valid sum that
  evaluates like Python, or the package's ConfigError: never any other exception.
"""

import math

import numpy as np
import pytest

from vtolftc.base.expressions import evaluate_terms
from vtolftc.errors import ConfigError
from vtolftc.model.signals import SignalBank, parse_terms

COMPILED_LOOP = False  # small kernels of their own only: run while another worker compiles the loop (conftest)

NS = {"sin": math.sin, "cos": math.cos, "exp": math.exp, "pi": math.pi, "e": math.e, "__builtins__": {}}


def _evaluate(terms, t):
    bank = SignalBank.build([terms], [0.0], [0.0])
    return bank.evaluate(np.asarray(t))[:, 0]


def _number(rng) -> str:
    v = rng.choice([rng.uniform(-3, 3), rng.integers(-5, 6), rng.uniform(-1, 1) * 10.0 ** rng.integers(-4, 3)])
    text = repr(float(v)) if rng.random() < 0.7 else str(int(round(float(v))))
    return f"({text})" if text.startswith("-") else text


def _term(rng) -> str:
    c, a, b = _number(rng), _number(rng), _number(rng)
    kind = rng.integers(0, 6)
    sp = " " if rng.random() < 0.5 else ""
    core = [
        c,
        f"{c}{sp}*{sp}t",
        f"{c}*sin({a}*t{sp}+{sp}{b})",
        f"{c}*cos({sp}{a}*t - {b})",
        f"{c}*exp(-abs_a*t + {b})".replace("abs_a", str(abs(float(a.strip("()"))) / 10)),
        f"t/{abs(float(c.strip('()'))) + 1.0:g}",
    ][kind]
    if rng.random() < 0.2:
        core = f"({core})"
    if rng.random() < 0.15:
        core = f"2*{core}" if rng.random() < 0.5 else f"{core}/4"
    return core


@pytest.mark.parametrize("seed", range(4))
def test_random_valid_sums_evaluate_like_python(seed):
    rng = np.random.default_rng(seed)
    times = np.array([0.0, 0.37, 1.0, 2.5, 7.9])
    for _ in range(150):
        n = int(rng.integers(1, 12))
        expr = _term(rng)
        for _ in range(n - 1):
            expr += rng.choice([" + ", " - ", "+", "-"]) + _term(rng)
        if rng.random() < 0.2:
            expr = "-" + f"({expr})"
        got = _evaluate(parse_terms(expr, "x"), times)
        want = np.array([eval(expr, dict(NS, t=float(t))) for t in times])  # noqa: S307 - the reference
        np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-10, err_msg=expr)


@pytest.mark.parametrize("seed", range(2))
def test_numpys_evaluation_of_the_terms_is_the_loops_to_the_last_bits(seed):
    """``evaluate_terms`` (NumPy, what validation checks a signal's range with) against the loop's kernel (the C
    library's functions) over 4,001 times up to 600 s: within 1e-13 of the terms' summed size; an exp that
    overflows is inf in both."""
    rng = np.random.default_rng(200 + seed)
    times = np.linspace(0.0, 600.0, 4001)
    for _ in range(100):
        expr = "+".join(_term(rng) for _ in range(int(rng.integers(1, 8))))
        terms = parse_terms(expr, "x")
        size = sum(abs(c) * (max(1.0, times[-1]) if k == 1 else 1.0) for k, c, _, _ in terms)
        np.testing.assert_allclose(evaluate_terms(terms, times), _evaluate(terms, times), rtol=0,
                                   atol=1e-13 * max(size, 1e-300), err_msg=expr)  # fmt: skip
    over = parse_terms("2*exp(3*t) - 1", "x")
    np.testing.assert_array_equal(evaluate_terms(over, [0.0, 300.0]), _evaluate(over, [0.0, 300.0]))
    assert np.isinf(evaluate_terms(over, [300.0])[0])


TOKENS = [
    "t",
    "1",
    "2.5",
    "1e-3",
    "1e400",
    "0",
    "pi",
    "e",
    "x",
    "sin",
    "cos",
    "exp",
    "log",
    "abs",
    "(",
    ")",
    "+",
    "-",
    "*",
    "/",
    "**",
    "//",
    "%",
    ",",
    ".",
    "[",
    "]",
    "'",
    '"',
    "=",
    "==",
    "lambda",
    "import",
    "__class__",
    " ",
    "\\",
    "\n",
    "\0",
    "if",
    "else",
    "t(",
    "sin(",
    "exp(",
    "j",
    "1j",
    "@",
    "~",
    "not",
    ">",
    "<",
    "{",
    "}",
]


@pytest.mark.parametrize("seed", range(4))
def test_random_garbage_is_a_sum_or_a_config_error_never_anything_else(seed):
    rng = np.random.default_rng(100 + seed)
    accepted = refused = 0
    for k in range(1500):
        if k % 2:  # tokens at random
            expr = "".join(rng.choice(TOKENS) for _ in range(int(rng.integers(1, 14))))
        else:  # a valid sum with a few characters cut, doubled or replaced
            chars = list(_term(rng) + rng.choice(["+", "-"]) + _term(rng))
            for _ in range(int(rng.integers(1, 4))):
                i = int(rng.integers(0, len(chars)))
                op = rng.integers(0, 3)
                if op == 0 and len(chars) > 1:
                    del chars[i]
                elif op == 1:
                    chars.insert(i, chars[i])
                else:
                    chars[i] = str(rng.choice(TOKENS))
            expr = "".join(chars)
        try:
            terms = parse_terms(expr, "x")
        except ConfigError as exc:
            refused += 1
            assert len(str(exc)) < 600
            continue
        accepted += 1
        try:
            want = eval(expr.strip(), dict(NS, t=0.7))  # noqa: S307 - the reference
        except (ArithmeticError, TypeError, ValueError, SyntaxError, NameError, RecursionError):
            continue
        if isinstance(want, (int, float)) and math.isfinite(want):
            np.testing.assert_allclose(_evaluate(terms, [0.7]), [want], rtol=1e-9, atol=1e-9, err_msg=expr)
    assert accepted > 100 and refused > 500  # both branches are exercised
