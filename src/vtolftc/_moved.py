"""The modules' names before the package was put in folders, kept importable.

``from vtolftc.config import Vehicle``, ``import vtolftc.batch`` and the like still work: each old
name is the new module itself (not a copy). Modules the package imports anyway are bound at once;
the others are found on first import by a finder, so that nothing is imported before it is asked
for (Matplotlib stays unloaded until a figure is drawn). ``vtolftc.simulate`` stays the function;
``from vtolftc.simulate import pack_vehicle`` still finds the module.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.util
import sys

MOVED = {  # old name -> new name, under vtolftc
    "schema": "scenario.schema",
    "config": "scenario.config",
    "sizing": "scenario.sizing",
    "layout": "sim.records",
    "rotation": "model.rotation",
    "dynamics": "model.dynamics",
    "actuators": "model.actuators",
    "signals": "model.signals",
    "references": "model.references",
    "sensors": "model.sensors",
    "wind": "model.wind",
    "stepping": "control.stepping",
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
    "outputs": "io.outputs",
    "plots": "io.plots",
    "animate": "io.animate",
}
PACKAGE = __name__.rpartition(".")[0]


class _Alias(importlib.abc.Loader):
    """Loads an old name as the new module itself, its own spec kept."""

    def __init__(self, new: str):
        self.new = new
        self.spec = None

    def create_module(self, spec):
        module = importlib.import_module(f"{PACKAGE}.{self.new}")
        self.spec = module.__spec__
        return module

    def exec_module(self, module):
        module.__spec__ = self.spec  # the import machinery set the alias's; the module keeps its own


class MovedFinder(importlib.abc.MetaPathFinder):
    """Finds ``vtolftc.<old name>`` as the module it became."""

    def find_spec(self, fullname, path=None, target=None):
        head, _, old = fullname.rpartition(".")
        if head != PACKAGE or old not in MOVED:
            return None
        return importlib.util.spec_from_loader(fullname, _Alias(MOVED[old]))


def install(package) -> None:
    """Bind the old names of the modules already imported, and find the others when asked."""
    for old, new in MOVED.items():
        module = sys.modules.get(f"{PACKAGE}.{new}")
        if module is not None:
            sys.modules.setdefault(f"{PACKAGE}.{old}", module)
            if not hasattr(package, old):  # vtolftc.simulate is the function
                setattr(package, old, module)
    if not any(isinstance(f, MovedFinder) for f in sys.meta_path):
        sys.meta_path.append(MovedFinder())
