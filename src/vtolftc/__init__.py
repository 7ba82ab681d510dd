"""vtolftc: robust fault-tolerant flight control of underactuated VTOL UAVs.

Implements the system of "Robust Fault-Tolerant Control for Underactuated Takeoff and
Landing UAVs": the plant (4)-(7), the faults (8)-(9) and (12)-(14), the hierarchical law
(20)-(28), the paper's conditions and the simulation studies of its Section V.

Typical use::

    from vtolftc import load_scenario, simulate
    result = simulate(load_scenario("paper-a"), controller="rftc")
    print(result.status, result.metrics()["pos_err_final"])
"""

import sys

from .errors import ConfigError, VtolftcError
from .scenario.config import Scenario, load_scenario, preset_names
from .sim.result import ExitStatus, SimulationResult
from .sim.run import simulate
from .sim.stepping import Command, Controller, Setpoint, State, plant_step

__all__ = [
    "Command",
    "ConfigError",
    "Controller",
    "ExitStatus",
    "Scenario",
    "SimulationResult",
    "Setpoint",
    "State",
    "VtolftcError",
    "load_scenario",
    "plant_step",
    "preset_names",
    "simulate",
]
__version__ = "0.2.0"

from . import _moved  # noqa: E402 - the modules' old names, once the package is imported

_moved.install(sys.modules[__name__])


def __getattr__(name: str):  # vtolftc.config and the other old module names: they warn, then work
    return _moved.attribute(name)
