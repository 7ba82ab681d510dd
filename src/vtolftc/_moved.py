"""The modules' names before they moved, kept importable for a while, each with a DeprecationWarning
that names the new module.

``from vtolftc.config import Vehicle``, ``import vtolftc.batch``, ``from vtolftc.sim.records import
CO_T`` and the like still work: each old name is the new module itself (not a copy), found on first
import by a finder (and ``vtolftc.config`` as an attribute of the package, through its ``__getattr__``),
so that nothing is imported before it is asked for. ``vtolftc.simulate`` stays the function; ``from
vtolftc.simulate import pack_vehicle`` still finds the module. A later version removes these names.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.util
import sys
import warnings

MOVED = {  # old name -> new name, under vtolftc
    "schema": "base.schema",
    "config": "scenario.config",
    "sizing": "control.sizing",
    "layout": "base.records",
    "rotation": "model.rotation",
    "dynamics": "model.dynamics",
    "actuators": "model.actuators",
    "signals": "model.signals",
    "references": "model.references",
    "sensors": "model.sensors",
    "wind": "model.wind",
    "stepping": "sim.stepping",
    "packing": "sim.packing",
    "loop": "sim.loop",
    "simulate": "sim.run",
    "batch": "sim.batch",
    "result": "sim.result",
    "conditions": "studies.conditions",
    "compare": "studies.compare",
    "report": "studies.reproduce",
    "run_report": "studies.run_report",
    "campaign": "studies.campaign",
    "campaign_report": "studies.campaign_report",
    "outputs": "base.outputs",
    "plots": "io.plots",
    "animate": "io.animate",
    # moved when the layers were made to hold (base/ at the bottom)
    "sim.records": "base.records",
    "sim.windows": "base.windows",
    "scenario.schema": "base.schema",
    "scenario.sizing": "control.sizing",
    "control.stepping": "sim.stepping",
    "io.outputs": "base.outputs",
}
PACKAGE = __name__.rpartition(".")[0]


def warn_moved(old: str, new: str, stacklevel: int = 3) -> None:
    warnings.warn(f"{old} is now {new}: import that (the old name goes in a later version)", DeprecationWarning,
                  stacklevel=stacklevel)  # fmt: skip


class _Alias(importlib.abc.Loader):
    """Loads an old name as the new module itself, its own spec kept."""

    def __init__(self, old: str, new: str):
        self.old = old
        self.new = new
        self.spec = None

    def create_module(self, spec):
        warn_moved(f"{PACKAGE}.{self.old}", f"{PACKAGE}.{self.new}", stacklevel=5)
        module = importlib.import_module(f"{PACKAGE}.{self.new}")
        self.spec = module.__spec__
        return module

    def exec_module(self, module):
        module.__spec__ = self.spec  # the import machinery set the alias's; the module keeps its own


class MovedFinder(importlib.abc.MetaPathFinder):
    """Finds ``vtolftc.<old name>`` as the module it became."""

    def find_spec(self, fullname, path=None, target=None):
        if not fullname.startswith(PACKAGE + "."):
            return None
        old = fullname[len(PACKAGE) + 1 :]
        if old not in MOVED:
            return None
        return importlib.util.spec_from_loader(fullname, _Alias(old, MOVED[old]))


def attribute(name: str):
    """``vtolftc.<old name>`` read as an attribute of the package (the package's ``__getattr__``)."""
    if name not in MOVED:
        raise AttributeError(f"module {PACKAGE!r} has no attribute {name!r}")
    return importlib.import_module(f"{PACKAGE}.{name}")  # through the finder: it warns


def install(package) -> None:
    """Find the old names when they are asked for. ``vtolftc.simulate`` is bound at once: importing
    it through the finder would make the package's attribute the module instead of the function
    (the names re-exported by ``sim.run`` warn on their own)."""
    sys.modules.setdefault(f"{PACKAGE}.simulate", importlib.import_module(f"{PACKAGE}.{MOVED['simulate']}"))
    if not any(isinstance(f, MovedFinder) for f in sys.meta_path):
        sys.meta_path.append(MovedFinder())
