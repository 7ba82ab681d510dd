"""The tables of the presets sized from the airframe (docs/practical.md, docs/design.md), measured.

    python benchmarks/sized_presets.py

1. The ablation of the integral action and of (23b), (28b): each sized preset as shipped (t_final =
   onset + 20 s) with rftc, then without ki_p, without ki_a, without both, and with eps_bar =
   eps_bar_tau = 0; the settled RMS of abs(p - p_r) over [onset + metrics.settle_time, t_final] and
   the control steps the allocator cut.
2. Exact against noisy sensors (practical-a-noisy's figures) for airframe-fault, crazyflie-fault and
   hummingbird-fault: the settled RMS, the torque increments per control step after 1 s, the cuts.
"""

from __future__ import annotations

import time

from vtolftc import load_scenario, simulate

PRESETS = ("airframe-fault", "crazyflie-fault", "crazyflie-circle-fault", "hummingbird-fault", "hummingbird-circle-fault")
ABLATION = (
    ("rftc", []),
    ("without ki_p", ["controller.ki_p=0"]),
    ("without ki_a", ["controller.ki_a=0"]),
    ("without both", ["controller.ki_p=0", "controller.ki_a=0"]),
    ("without (23b), (28b)", ["controller.eps_bar=0", "controller.eps_bar_tau=0"]),
)


def _rms(m: dict) -> str:
    v = m["pos_err_rms_settled"]
    return f"{m['status']}" if m["status"] != "completed" else ("-" if v is None else f"{v:.2g} m")


def main() -> None:
    import sys

    sys.path.insert(0, __file__.rsplit("/", 1)[0])
    from sensors_and_wind import noisy

    t0 = time.perf_counter()
    print("| preset | " + " | ".join(a for a, _ in ABLATION) + " | cuts (rftc) |")
    print("|---|" + "---|" * (len(ABLATION) + 1))
    for p in PRESETS:
        ms = [simulate(load_scenario(p, sets)).metrics() for _, sets in ABLATION]
        cut = ms[0].get("rotor_saturation_fraction")
        print(f"| `{p}` | " + " | ".join(_rms(m) for m in ms) + f" | {cut:.3g} |", flush=True)
    print("\n| preset | exact: RMS, increments [N m] | noisy: RMS, increments [N m], cuts |")
    print("|---|---|---|")
    for p in ("airframe-fault", "crazyflie-fault", "hummingbird-fault"):
        cells = []
        for sets in ([], noisy(p)):
            m = simulate(load_scenario(p, sets)).metrics()
            inc = [float(f"{v:.2g}") for v in m["torque_increment_rms_after_1s"]]
            cells.append(f"{_rms(m)}, {inc}, {100 * m['rotor_saturation_fraction']:.2g} % cut")
        print(f"| {p} | " + " | ".join(cells) + " |", flush=True)
    print(f"\n({time.perf_counter() - t0:.1f} s)")


if __name__ == "__main__":
    main()
