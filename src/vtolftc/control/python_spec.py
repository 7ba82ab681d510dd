"""The text that names a controller written in Python: ``module:factory`` or
``module:factory(arg, key=value, ...)``, its arguments Python literals.

The text is what ``--controller``, ``compare --controllers``, a campaign's ``controllers`` and a
run folder's ``scenario.toml`` (``controller.name``) hold; it is parsed here without executing
anything (``ast.literal_eval`` of each argument: numbers, strings, lists, tuples, dicts, True,
False, None), and the controller is made as ``factory(scenario, *args, **kwargs)`` by
``vtolftc.sim.callback.load_controller``.

A Python controller handed to ``simulate`` as an object, with no text that makes it, is recorded as
``<python NAME>`` (``object_label``): a run folder that says so cannot fly again by itself.
"""

from __future__ import annotations

import ast
from dataclasses import dataclass
from typing import Any

from ..errors import ConfigError

LITERALS = "Python literals (numbers, strings, lists, tuples, dicts, True, False, None)"
FORM = "module:factory or module:factory(key=value, ...)"


@dataclass(frozen=True)
class PythonSpec:
    """A parsed ``module:factory(args)``: the module to import, the dotted name in it, the arguments."""

    module: str
    attr: str
    args: tuple
    kwargs: tuple  # (name, value) pairs, in the order given

    @property
    def text(self) -> str:
        """The canonical text: what a run folder records and a rerun parses back to the same spec."""
        inner = [repr(a) for a in self.args] + [f"{k}={v!r}" for k, v in self.kwargs]
        return f"{self.module}:{self.attr}" + (f"({', '.join(inner)})" if inner else "")


def is_python_spec(text: Any) -> bool:
    """Whether a controller name is the text of a Python controller (``module:factory...``)."""
    return isinstance(text, str) and ":" in text and not is_object_label(text)


def is_object_label(text: Any) -> bool:
    """Whether a controller name records a Python object that no text makes (``object_label``)."""
    return isinstance(text, str) and text.startswith("<python ") and text.endswith(">")


def names_python(text: Any) -> bool:
    """Whether a controller name is a Python controller's: its text, or the label of a recorded object."""
    return is_python_spec(text) or is_object_label(text)


def object_label(name: str) -> str:
    """How a run records a Python controller given as an object (its ``name``)."""
    return f"<python {name}>"


def _dotted(node: ast.AST) -> str | None:
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Attribute):
        head = _dotted(node.value)
        return None if head is None else f"{head}.{node.attr}"
    return None


def parse(text: str, key: str = "--controller") -> PythonSpec:
    """The ``PythonSpec`` of ``text``; ConfigError naming ``key``, the text and what is wrong."""
    if not isinstance(text, str):
        raise ConfigError(key, text, f"a Python controller's text, {FORM}")
    module, sep, rest = text.partition(":")
    module, rest = module.strip(), rest.strip()
    if not sep or not module or not rest:
        raise ConfigError(key, text, f"a registered name, or {FORM} (e.g. mypkg.laws:MyController)")
    if not all(part.isidentifier() for part in module.split(".")):
        raise ConfigError(key, text, f"{FORM}, with a module name of dotted identifiers ({module!r} is not)")
    try:
        tree = ast.parse(rest, mode="eval").body
    except SyntaxError as exc:
        raise ConfigError(key, text, f"{FORM} ({exc.msg} in {rest!r})") from None
    call = tree if isinstance(tree, ast.Call) else None
    attr = _dotted(call.func if call is not None else tree)
    if attr is None:
        raise ConfigError(key, text, f"{FORM}: after ':' a name in the module, optionally called with arguments")
    args: list = []
    kwargs: list = []
    if call is not None:
        for i, node in enumerate(call.args):
            if isinstance(node, ast.Starred):
                raise ConfigError(key, text, f"{FORM} without *args (write each argument)")
            args.append(_literal(node, f"argument {i + 1}", key, text))
        for kw in call.keywords:
            if kw.arg is None:
                raise ConfigError(key, text, f"{FORM} without **kwargs (write each key)")
            kwargs.append((kw.arg, _literal(kw.value, kw.arg, key, text)))
    return PythonSpec(module, attr, tuple(args), tuple(kwargs))


def _literal(node: ast.AST, what: str, key: str, text: str):
    try:
        return ast.literal_eval(node)
    except (ValueError, TypeError, SyntaxError, MemoryError, RecursionError):
        shown = ast.unparse(node)
        raise ConfigError(key, text, f"arguments that are {LITERALS}; {what} = {shown[:60]} is not") from None


def split_names(text: str) -> list[str]:
    """A comma-separated list of controllers (``compare --controllers``), its commas inside a Python
    controller's brackets or quotes kept: ``rftc,m:C(k=[1, 2])`` is two names."""
    out, depth, quote, cur = [], 0, "", []
    for ch in text:
        if quote:
            quote = "" if ch == quote else quote
        elif ch in "'\"":
            quote = ch
        elif ch in "([{":
            depth += 1
        elif ch in ")]}":
            depth = max(0, depth - 1)
        elif ch == "," and depth == 0:
            out.append("".join(cur).strip())
            cur = []
            continue
        cur.append(ch)
    out.append("".join(cur).strip())
    return [n for n in out if n]
