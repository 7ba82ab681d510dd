"""The package's structure: no import cycle, no private name imported across modules, and the
modules' old names (before the folders) still importable as the same modules."""

import ast
import subprocess
import sys
from pathlib import Path

COMPILED_LOOP = False  # nothing here runs the compiled loop in this process (conftest._compiled_once)

PKG = Path(__file__).resolve().parents[1] / "src" / "vtolftc"


def _modules() -> dict[str, Path]:
    out = {}
    for p in PKG.rglob("*.py"):
        parts = ["vtolftc", *p.relative_to(PKG).with_suffix("").parts]
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = p
    return out


def _imports(name: str, path: Path, modules: dict) -> list[tuple[str, str | None]]:
    """(module imported, name imported from it or None) for every import anywhere in the file."""
    is_pkg = path.name == "__init__.py"
    here = name.split(".") if is_pkg else name.split(".")[:-1]
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out += [(a.name, None) for a in node.names if a.name.startswith("vtolftc")]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = here[: len(here) - (node.level - 1)]
                mod = ".".join([*base, *([node.module] if node.module else [])])
            else:
                mod = node.module or ""
            if not mod.startswith("vtolftc"):
                continue
            for a in node.names:
                sub = f"{mod}.{a.name}"
                out.append((sub, None) if sub in modules else (mod, a.name))
    return out


def test_no_import_cycle_and_no_private_name_imported_across_modules():
    modules = _modules()
    graph = {m: set() for m in modules}
    private = []
    for m, p in modules.items():
        for target, name in _imports(m, p, modules):
            if target in modules and target != m:
                graph[m].add(target)
            if name is not None and name.startswith("_") and not name.startswith("__") and target != m:
                private.append(f"{m} <- {target}.{name}")
    assert private == []

    def parents(m):  # importing a.b.c runs a/__init__ and a/b/__init__ first
        parts = m.split(".")
        return {".".join(parts[:i]) for i in range(1, len(parts))} & set(modules)

    cycles, state = [], {}

    def visit(m, stack):
        state[m] = 1
        stack.append(m)
        for n in sorted(graph[m]):
            if n in parents(m) or m in parents(n):
                continue  # a package and its own modules
            if state.get(n) == 1:
                cycles.append(stack[stack.index(n) :] + [n])
            elif n not in state:
                visit(n, stack)
        stack.pop()
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m, [])
    assert cycles == []


def test_the_package_imports_its_modules_by_their_new_names():
    """The old names are for users' code: inside the package every import names a real module."""
    from vtolftc._moved import MOVED

    modules = _modules()
    old = {f"vtolftc.{name}" for name in MOVED}
    bad = []
    for m, p in modules.items():
        if p.name == "_moved.py":
            continue
        for target, name in _imports(m, p, modules):
            full = f"{target}.{name}" if name is not None else target
            if target in old or full in old:
                bad.append(f"{m} imports {full}")
    assert bad == []


def test_the_old_module_names_are_the_new_modules_warn_and_load_nothing_early():
    """``vtolftc.config``, ``vtolftc.layout``, ``vtolftc.sim.records`` ... are the moved modules themselves
    and each warns (DeprecationWarning naming the new module); so do the old record prefixes and
    ``sim.run``'s re-exports; ``vtolftc.simulate`` is still the function; importing the package loads
    no Matplotlib and warns of nothing."""
    code = (
        "import sys, warnings\n"
        "warnings.simplefilter('error', DeprecationWarning)\n"
        "import vtolftc\n"
        "assert 'matplotlib' not in sys.modules, 'matplotlib loaded by import vtolftc'\n"
        "from vtolftc._moved import MOVED\n"
        "import importlib\n"
        "for old, new in MOVED.items():\n"
        "    if old == 'simulate':\n"
        "        continue  # bound at once: vtolftc.simulate stays the function\n"
        "    b = importlib.import_module('vtolftc.' + new)\n"
        "    sys.modules.pop('vtolftc.' + old, None)\n"
        "    with warnings.catch_warnings(record=True) as w:\n"
        "        warnings.simplefilter('always')\n"
        "        a = importlib.import_module('vtolftc.' + old)\n"
        "    assert a is b and a.__spec__.name == 'vtolftc.' + new, (old, new)\n"
        "    assert any(x.category is DeprecationWarning and 'vtolftc.' + new in str(x.message) for x in w), old\n"
        "warnings.simplefilter('ignore', DeprecationWarning)\n"
        "from vtolftc.batch import simulate_batch\n"
        "from vtolftc.simulate import pack_vehicle\n"
        "from vtolftc.layout import CO_T\n"
        "warnings.simplefilter('error', DeprecationWarning)\n"
        "for name in ('ST_THRUST_MAX', 'S_DT'):\n"
        "    try:\n"
        "        getattr(importlib.import_module('vtolftc.base.records'), name)\n"
        "    except DeprecationWarning as e:\n"
        "        assert 'STAT_THRUST_MAX' in str(e) or 'SIM_DT' in str(e), e\n"
        "    else:\n"
        "        raise AssertionError(name + ' did not warn')\n"
        "try:\n"
        "    from vtolftc.sim.run import pack_vehicle\n"
        "except DeprecationWarning as e:\n"
        "    assert 'vtolftc.sim.packing' in str(e), e\n"
        "else:\n"
        "    raise AssertionError('sim.run.pack_vehicle did not warn')\n"
        "assert callable(vtolftc.simulate) and vtolftc.simulate.__name__ == 'simulate'\n"
        "print('ok')\n"
    )
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0 and p.stdout.strip() == "ok", p.stderr[-2000:]


def test_the_docs_controller_table_is_the_registry():
    from vtolftc.control.registry import CONTROLLERS

    text = (PKG.parents[1] / "docs" / "architecture.md").read_text()
    section = text.split("## The controllers", 1)[1].split("\n## ", 1)[0]
    rows = [line for line in section.splitlines() if line.startswith("| `")]
    table = [tuple(cell.strip().strip("`") for cell in row.strip("|").split("|")) for row in rows]
    assert table == [(n, c.law, c.description) for n, c in CONTROLLERS.items()]


def _compiled_closure(modules: dict) -> set[str]:
    """The modules that hold compiled code (they import numba's njit or the package's kernel, leaf or
    allocating(_leaf) decorators), and every module of the package they import, directly or not."""
    compiled = set()
    deps = {}
    for m, p in modules.items():
        deps[m] = {t for t, _ in _imports(m, p, modules) if t in modules}
        for node in ast.walk(ast.parse(p.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module and any(
                (node.module.endswith("_jit") and a.name in ("kernel", "leaf", "allocating", "allocating_leaf"))
                or (node.module == "numba" and a.name == "njit")
                for a in node.names
            ):
                compiled.add(m)
    seen, todo = set(), list(compiled)
    while todo:
        m = todo.pop()
        if m not in seen:
            seen.add(m)
            todo += deps[m]
    return seen


def test_the_files_left_out_of_the_compile_cache_key_hold_nothing_compiled_code_reads():
    """``_jit.UNCOMPILED`` is left out of the cache's source hash: none of its modules may hold compiled
    code or be imported by a module that does, or an edit there would leave stale compiled code."""
    from vtolftc._jit import UNCOMPILED, hashed

    modules = _modules()
    closure = _compiled_closure(modules)
    assert "vtolftc.sim.loop" in closure and "vtolftc.base.records" in closure and "vtolftc.control.rftc" in closure
    left_out = {m for m, p in modules.items() if not hashed(p.relative_to(PKG))}
    assert left_out and {m.split(".")[1] for m in left_out} >= {"studies", "io"}
    assert closure & left_out == set(), sorted(closure & left_out)
    assert all(not hashed(Path(u)) for u in UNCOMPILED)


def test_the_packages_keep_the_layers_docs_architecture_md_states():
    """Every import (lazy ones too) goes from a package to one below it in the order the architecture
    page states, or stays inside its own package: no package-level cycle (scenario/ above control/,
    sim/ above scenario/, base/ at the bottom)."""
    text = (PKG.parents[1] / "docs" / "architecture.md").read_text()
    line = next(ln for ln in text.splitlines() if ln.startswith("Layers, bottom to top:"))
    order = [u.strip().strip("`").rstrip("/") for u in line.split(":", 1)[1].split("<")]
    modules = _modules()
    unit = lambda m: m.split(".")[1] if m.count(".") >= 1 else "__init__"  # noqa: E731
    assert {unit(m) for m in modules} <= set(order) | {"__init__"}, sorted({unit(m) for m in modules} - set(order))
    upward = []
    for m, p in modules.items():
        if p.name == "__init__.py" and m == "vtolftc":
            continue  # the package's face imports from every layer
        for target, _ in _imports(m, p, modules):
            u, t = unit(m), unit(target) if target != "vtolftc" else "__init__"
            if t in order and u in order and order.index(t) > order.index(u):
                upward.append(f"{m} ({u}) imports {target} ({t})")
    assert upward == []


DECORATORS = {"kernel", "leaf", "allocating", "releasing", "allocating_leaf", "lanes", "lane_driver"}


def _compiled_functions(tree: ast.Module) -> list[ast.FunctionDef]:
    """The functions of a module that are compiled: decorated with one of the package's decorators, or
    handed to one (``_steps = kernel(_steps_impl)``)."""
    wrapped = {a.id for n in ast.walk(tree) if isinstance(n, ast.Call) and getattr(n.func, "id", None) in DECORATORS
               for a in n.args if isinstance(a, ast.Name)}  # fmt: skip
    out = []
    for fn in ast.walk(tree):
        if isinstance(fn, ast.FunctionDef):
            names = {getattr(d.func if isinstance(d, ast.Call) else d, "id", None) for d in fn.decorator_list}
            names |= {getattr(d.func if isinstance(d, ast.Call) else d, "attr", None) for d in fn.decorator_list}
            if names & DECORATORS or fn.name in wrapped:
                out.append(fn)
    return out


def test_compiled_code_calls_the_elementary_functions_never_the_c_librarys():
    """Every compiled function calls ``vtolftc.base.elementary``'s exp, tanh, sin, cos, ... rather than
    ``math``'s, so that the scalar engine and the lanes (which can call no other) compute the same
    numbers: ``simulate`` and ``simulate_batch(engine="lanes")`` agree to the bit. A law written with
    ``math.tanh`` would fly, and differ between the engines by the functions' ulp."""
    from vtolftc.base.elementary import STANDS_FOR

    found, seen = [], 0
    for m, p in _modules().items():
        if m == "vtolftc.base.elementary":  # theirs: sin, cos and tan beyond their domain are the C library's
            continue
        for fn in _compiled_functions(ast.parse(p.read_text())):
            seen += 1
            for node in ast.walk(fn):
                f = node.func if isinstance(node, ast.Call) else None
                if isinstance(f, ast.Attribute) and getattr(f.value, "id", None) == "math" and f.attr in STANDS_FOR:
                    found.append(f"{m}.{fn.name} line {node.lineno}: math.{f.attr} (write elementary.{f.attr})")
    assert seen > 100  # the scan sees the compiled functions (the loop's, the laws', the plant's)
    assert not found, "\n".join(found)
