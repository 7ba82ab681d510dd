"""The practical presets over their full 60 s, and what each modification of the law buys.

    python benchmarks/practical_presets.py

1. practical-a, practical-b and quad-rotor-fault with rftc and the baseline: the metrics the
   presets are held to (docs/practical.md) and the baseline's after-fault RMS ratio;
2. an ablation on practical-a: each modification switched back to the paper's law alone (the
   other modifications kept), and the paper's law itself at the practical control period.
The numbers in docs/practical.md come from this script.
"""

from __future__ import annotations

import time

from vtolftc import load_scenario, simulate

KEYS = (
    "status",
    "t_end",
    "torque_max_abs",
    "pos_err_rms_settled",
    "pos_err_peak_after_fault",
    "yaw_err_final",
    "thrust_max_over_weight",
    "torque_max_abs_after_1s",
    "torque_reversals_per_s",
    "u_cz_min",
)

ABLATION = (
    ("practical-a as shipped", []),
    ("no position boundary layer (eta_floor_p = 0)", ["controller.eta_floor_p=0"]),
    ("no attitude boundary layer (kappa_a = 0)", ["controller.kappa_a=0"]),
    ("finite differences of (21) (derivatives = difference)", ["controller.derivatives='difference'"]),
    ("filtered command at 40 rad/s", ["controller.filter_bandwidth=40"]),
    ("no rate limit on the filtered yaw command", ["controller.filter_yaw_rate_max=0"]),
    ("no force-command limits", ["controller.thrust_max_g=0", "controller.tilt_max=0", "controller.thrust_min_g=0"]),
    ("paper's k_a = 12 N m s, unscaled", ["controller.k_a_scaling='none'", "controller.k_a=12"]),
    ("paper's bounds eps_bar = 0.5, eps_bar_tau = 0.8", ["controller.eps_bar=0.5", "controller.eps_bar_tau=0.8"]),
    ("paper's c_a = 12", ["controller.c_a=12"]),
    ("kappa_a = 0 at control_dt = 2 ms", ["controller.kappa_a=0", "sim.control_dt=2e-3"]),
    ("as shipped at control_dt = 2 ms", ["sim.control_dt=2e-3"]),
    ("kappa_a = 0, inertia / 2", ["controller.kappa_a=0", "vehicle.inertia=[2.428e-3,2.428e-3,4.4005e-3]"]),
    ("as shipped, inertia / 2", ["vehicle.inertia=[2.428e-3,2.428e-3,4.4005e-3]"]),
)


def _fmt(v) -> str:
    if isinstance(v, list):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    if isinstance(v, float):
        return f"{v:.3g}"
    return "-" if v is None else str(v)


def _line(label: str, m: dict) -> str:
    return f"| {label} | " + " | ".join(_fmt(m[k]) for k in KEYS) + " |"


def main() -> None:
    t0 = time.perf_counter()
    print("| run | " + " | ".join(KEYS) + " |")
    print("|---|" + "---|" * len(KEYS))
    for name in ("practical-a", "practical-b", "quad-rotor-fault"):
        scn = load_scenario(name)
        m = simulate(scn).metrics()
        b = simulate(scn, "baseline").metrics()
        print(_line(f"{name} / rftc", m))
        print(_line(f"{name} / baseline", b))
        ratio = b["pos_err_rms_settled"] / m["pos_err_rms_settled"]
        extra = ""
        if "rotor_utilisation_max_after_fault" in m:
            extra = (
                f"; rotor command up to {m['rotor_utilisation_max_after_fault']:.3f} of f_max after the fault, "
                f"allocator cut in {m['rotor_saturation_fraction']:.4f} of the control steps"
            )
        print(f"|   {name}: baseline / rftc after-fault RMS = {ratio:.3g}{extra} |")
    print()
    print("| practical-a with | " + " | ".join(KEYS) + " |")
    print("|---|" + "---|" * len(KEYS))
    for label, sets in ABLATION:
        print(_line(label, simulate(load_scenario("practical-a", sets)).metrics()))
    paper = load_scenario("paper-a", ["sim.dt=1e-3", "sim.control_dt=1e-3"])
    print(_line("the paper's law (paper-a) at control_dt = 1 ms", simulate(paper).metrics()))
    print(f"\n({time.perf_counter() - t0:.1f} s)")


if __name__ == "__main__":
    main()
