"""What the laws do with noisy sensors and Dryden turbulence (the tables of docs/design.md).

    python benchmarks/sensors_and_wind.py [--figure docs/figures/noise_torque.png]

Each scenario flown with the exact state, with practical-a-noisy's sensor figures (paper-a without
the 2 ms delay: 200 of its periods, beyond the stage's 50), and with Dryden turbulence at 5 m
(5 m/s at 6 m) felt through c_lin = 0.25 N s/m and CdA = 0.03 m^2. Prints status, after-fault RMS
and torque increments per control step; the figure shows tau_x of practical-a and airframe-fault,
exact against noisy, over one second after the fault.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import fields

from vtolftc import load_scenario, simulate

DRYDEN = ["vehicle.drag_linear=0.25", "vehicle.drag_area=0.03", "disturbance.turbulence='dryden'",
          "disturbance.dryden_wind6=5", "disturbance.dryden_altitude=5", "disturbance.seed=1"]  # fmt: skip


def noisy(preset: str) -> list[str]:
    """practical-a-noisy's [sensors] as --set lines (paper-a: without the delay)."""
    se = load_scenario("practical-a-noisy").sensors
    sets = [f"sensors.{f.name}={json.dumps(getattr(se, f.name))}" for f in fields(se)]
    return [s for s in sets if not s.startswith("sensors.delay")] if preset == "paper-a" else sets


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--figure", default=None)
    args = ap.parse_args()
    keep = {}
    for p in ("paper-a", "practical-a", "practical-b", "quad-rotor-fault", "airframe-fault"):
        for label, sets in (("exact", []), ("noisy", noisy(p)), ("dryden", DRYDEN)):
            for c in ("rftc", "baseline"):
                r = simulate(load_scenario(p, sets), c)
                m = r.metrics()
                inc = m["torque_increment_rms_after_1s"]
                rms = m["pos_err_rms_settled"]
                print(f"{p:16s} {label:6s} {c:8s} {m['status']:20s} t_end {m['t_end']:6.2f} "
                      f"rms {'-' if rms is None else f'{rms:.4g}'} "
                      f"dtau {'-' if inc is None else [float(f'{v:.3g}') for v in inc]}", flush=True)  # fmt: skip
                if c == "rftc" and label in ("exact", "noisy") and p in ("practical-a", "airframe-fault"):
                    keep[(p, label)] = r
    if args.figure:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(2, 1, figsize=(8, 5.5))
        for ax, p in zip(axes, ("practical-a", "airframe-fault"), strict=True):
            onset = keep[(p, "exact")].scenario.faults.first_onset()
            for label, style in (("noisy", "r-"), ("exact", "k-")):
                r = keep[(p, label)]
                sel = (r.time >= onset + 1) & (r.time <= onset + 2)
                ax.plot(r.time[sel], r["tau_n"][sel, 0], style, lw=0.8, label=f"{label} sensors")
            ax.set_title(f"{p}: tau_n,x one second after the fault (rftc)")
            ax.set_ylabel("N m")
            ax.legend(fontsize=8)
        axes[1].set_xlabel("t [s]")
        fig.tight_layout()
        fig.savefig(args.figure, dpi=100)
        print(f"wrote {args.figure}")


if __name__ == "__main__":
    main()
