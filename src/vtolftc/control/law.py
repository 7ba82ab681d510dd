"""What a control law declares: the one seam between a law and the rest of vtolftc.

A law is one module that ends with ``LAW = Law(...)``, plus one line in ``registry.LAW_MODULES``. From
that declaration everything else is derived: its keys join the scenario's ``[controller]``
section (``vtolftc keys``), its name joins ``--controller``, ``compare``'s default and the
campaigns, its step joins the compiled loop's dispatch (``registry.control_step``), and its hooks
are called where the loop calls hooks. Nothing else in the package names a law.

Adding a law (checklist; ``tests/test_controllers.py`` flies every law of the registry, and
``tests/test_new_law.py`` follows this checklist in a copy of the package):

1. In ``vtolftc/control/<name>.py``, declare its records over the flat arrays of
   ``vtolftc.base.records``: parameters ``C_* = PARAMS.field(width)`` on ``PARAMS = records.law_params()``
   (they follow the header ``C_KIND``, ``C_UCZ_STOP``, ``C_BARRIER_STOP``), state
   ``CS_* = STATE.field(width)`` on ``STATE = records.law_state()`` (zero before the first step).
2. Write its step kernel ``name_step(x, t, ref, veh, cp, cs, h, wk, vw, out)`` (``@kernel``: no
   I/O, no allocation): state ``x`` (N_X,) as the law measures it, time ``t`` [s], the reference
   output ``ref`` (N_REFOUT,), the vehicle as the law knows it ``veh`` (N_VEH,), its parameters
   ``cp``, its state ``cs`` (updated in place), the control period ``h`` [s], scratch ``wk``
   (4, 3, 3) and ``vw`` (5, 3), and the output record ``out`` (N_COUT,): at least ``CO_T``
   (thrust [N]), ``CO_TAU`` (body torque [N m]) and ``CO_FLAG``; zero what it does not use.
3. Declare its keys: a dict of ``schema.key(default, kind, ...)`` fields, named ``<name>_*``
   unless the law shares another's (the names must not clash with another law's).
4. Write ``pack(c, cp, ctx)``: the ``[controller]`` record ``c`` into its parameter fields of
   ``cp`` (the header is packed for it: ``C_KIND``, ``C_UCZ_STOP = 0``, ``C_BARRIER_STOP = 1``;
   a law that lets the user choose sets them); ``ctx`` (``PackContext``) has the control period, the vehicle the law knows and the
   actuators.
5. End the module with ``LAW = Law(name, description, step, params=PARAMS, state=STATE, keys=...,
   pack=pack)``, adding ``allocated`` (a kernel ``(cs, veh, h, unallocated)`` called after the
   rotor allocator cut the command), ``check`` (cross-key checks on the Scenario, raising
   ConfigError), ``size``, ``variants``, ``outputs`` (its own names of the shared output
   series it fills with something else) and ``metrics`` (which of the law-internal metrics of
   ``base.records.LAW_METRICS`` it defines, by what it writes to ``CO_UC`` and ``CO_FLAG``)
   where the law needs them.
6. Add the module's name to ``registry.LAW_MODULES``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from ..base.records import Record

OUTPUT_LEVELS = ("wrench",)  # the cascade levels a law may output: thrust and body torque


@dataclass(frozen=True)
class PackContext:
    """What a law's ``pack`` may read beside its keys.

    Attributes:
        control_dt: the control period h [s].
        vehicle: the vehicle as the law knows it (``Scenario.model_vehicle()``: model mass and inertia).
        actuators: the ``[actuators]`` record (its ``model`` and rotor ``time_constant``).
        measurement_delay: how old [s] the state the law is given is (``Scenario.measurement_delay``).
    """

    control_dt: float
    vehicle: Any
    actuators: Any
    measurement_delay: float = 0.0


@dataclass(frozen=True)
class Variant:
    """A named controller that flies a law with some of its keys changed (e.g. the paper's baseline).

    ``section`` maps the ``[controller]`` record to the one this controller flies."""

    name: str
    description: str
    section: Callable


@dataclass(frozen=True)
class Law:
    """Everything about one compiled control law (see the module's checklist).

    Attributes:
        name: its ``--controller`` name.
        description: one line for ``--controller`` help, ``compare`` and the docs.
        step: its step kernel.
        params: its parameter record (``records.law_params()``).
        state: its state record (``records.law_state()``).
        keys: its ``[controller]`` keys, name -> ``schema.key(...)`` field.
        pack: ``pack(c, cp, ctx)`` writes its parameters.
        output_level: the cascade level of its output (``OUTPUT_LEVELS``).
        allocated: a kernel ``(cs, veh, h, unallocated)`` (``veh``: the vehicle as the law knows it)
            called after each control step in which
            the rotor allocator cut the command (actuator feedback), or None.
        check: ``check(scenario)`` raising ConfigError for keys that do not go together, or None.
        size: ``size(c, raw, model, actuators, sim, plant)`` -> {key: (value, why)}: the keys it
            derives from the airframe with ``controller.sizing = "airframe"`` (``vtolftc.control.sizing``),
            or None.
        variants: further named controllers flying this law with other keys.
        outputs: the law's own names of the shared output series it writes something else into,
            name -> series of ``result.SERIES`` (se3 writes e_R where rftc writes s_a of (26):
            ``{"e_R": "s_a"}``), so that ``result["e_R"]`` reads what the law means.
        selectable: False for a law no scenario names (the compiled side of a Python controller,
            ``control/external.py``): it is dispatched but not among ``CONTROLLERS``.
        metrics: the metrics of a law's internals (``base.records.LAW_METRICS``: u_c,z of (23),
            the barrier of (26), the force command's limit) that this law defines; the others are
            None in its runs, "not defined for this law" in ``about`` and the reports.
        rotor_loss: the law flies on after a rotor is lost: it reads which rotors are out of the
            allocation (``veh[VEH_OUT]``), [fdi] runs for it (``fdi.model = "auto"``) and a quadrotor's
            faulted rotor leaves the allocation (``actuators.isolate = "auto"``).
    """

    name: str
    description: str
    step: Any
    params: Record
    state: Record
    keys: Mapping[str, Any]
    pack: Callable
    output_level: str = "wrench"
    allocated: Any = None
    check: Callable | None = None
    size: Callable | None = None
    variants: tuple[Variant, ...] = field(default=())
    outputs: Mapping[str, str] = field(default_factory=dict)
    selectable: bool = True
    metrics: tuple[str, ...] = ()
    rotor_loss: bool = False

    def __post_init__(self):
        if self.output_level not in OUTPUT_LEVELS:
            raise ValueError(f"law {self.name!r}: output_level {self.output_level!r} is not one of {OUTPUT_LEVELS}")
