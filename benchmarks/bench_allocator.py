"""The rotor stage's allocation: its cost per control step, by airframe and case, and a whole run's.

    python benchmarks/bench_allocator.py

1. ``allocate_wrench`` called in a compiled loop over 200,000 wrenches drawn around hover (the
   same draws for every airframe, scaled to it): the quad of airframe-fault in closed form, the same
   quad through the general allocator (its rotors as a "custom" table), hexa-fault's hexacopter
   with all six rotors and with rotor 2 out, octo-fault's octocopter with all eight and with 1 and
   2 out; mean ns per call, and the share of calls that needed the active set (wrench cut);
2. steps per second of whole runs (airframe-fault, hexa-fault, octo-fault, rftc), best of 3.
"""

from __future__ import annotations

import time

import numpy as np
from numba import njit

from vtolftc import load_scenario, simulate
from vtolftc.base import records as L
from vtolftc.model.actuators import ALLOC_WORK, allocate_wrench
from vtolftc.sim.packing import pack_rotor_faults, pack_vehicle

N = 200_000


@njit(cache=False)
def _many(thrusts, taus, veh, t, rf, held, f_act, f, un, work):
    cut = 0
    for i in range(thrusts.size):
        if allocate_wrench(thrusts[i], taus[i], veh, t, rf, held, f_act, f, un, work):
            cut += 1
    return cut


def _case(name, sets, t):
    s = load_scenario(name, sets)
    veh = pack_vehicle(s.vehicle, s.actuators)
    rf = pack_rotor_faults(s.faults)
    mg = s.vehicle.mass * s.vehicle.gravity
    rng = np.random.default_rng(0)
    thrusts = mg * rng.uniform(0.7, 1.4, N)
    # torques: a share of what the rotors make about each axis with one at f_max in favour
    taus = rng.normal(size=(N, 3)) * 0.15 * veh[L.VEH_ALLOC_S + 1 : L.VEH_ALLOC_S + 4] / s.vehicle.n_rotors
    f, un, work = np.zeros(L.MAX_ROTORS), np.zeros(4), np.zeros(ALLOC_WORK)
    held, f_act = np.full(L.MAX_ROTORS, np.nan), np.zeros(L.MAX_ROTORS)
    _many(thrusts[:10], taus[:10], veh, t, rf, held, f_act, f, un, work)  # compiled
    best = np.inf
    for _ in range(3):
        t0 = time.perf_counter()
        cut = _many(thrusts, taus, veh, t, rf, held, f_act, f, un, work)
        best = min(best, time.perf_counter() - t0)
    return best / N * 1e9, cut / N


def main() -> None:
    quad_table = ["vehicle.layout='custom'", "vehicle.spin='PNPN'",
                  "vehicle.rotor_positions=[[0.1591,0.1591,0],[0.1591,-0.1591,0],[-0.1591,-0.1591,0],[-0.1591,0.1591,0]]"]  # fmt: skip
    cases = [
        ("quad (airframe-fault), closed form", "airframe-fault", [], 0.0),
        ("quad (airframe-fault) as a rotor table, general allocator", "airframe-fault", quad_table, 0.0),
        ("hexacopter (hexa-fault), 6 rotors", "hexa-fault", [], 0.0),
        ("hexacopter (hexa-fault), rotor 2 out", "hexa-fault", [], 20.0),
        ("octocopter (octo-fault), 8 rotors", "octo-fault", [], 0.0),
        ("octocopter (octo-fault), rotors 1 and 2 out", "octo-fault", [], 20.0),
    ]
    print(f"allocate_wrench, {N:,} wrenches around hover, mean per call (best of 3):")
    for label, name, sets, t in cases:
        ns, share = _case(name, sets, t)
        print(f"  {label:<58} {ns:8.1f} ns   cut (active set) {100 * share:5.1f} %")
    print("whole runs, rftc, steps per second (best of 3):")
    for name in ("airframe-fault", "hexa-fault", "octo-fault"):
        scn = load_scenario(name)
        simulate(scn, "rftc")
        best = max(simulate(scn, "rftc").metrics()["steps_per_s"] for _ in range(3))
        print(f"  {name:<20} {best:12,.0f} steps/s")


if __name__ == "__main__":
    main()
