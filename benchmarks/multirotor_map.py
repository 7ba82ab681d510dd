"""The multirotor-map campaign beside the controllability of each cell: the table of docs/multirotors.md.

    python benchmarks/multirotor_map.py [FOLDER]    # FOLDER: a finished `vtolftc campaign multirotor-map --out FOLDER`

Without FOLDER it flies the campaign first (288 runs of 40 s, about 30 s on two cores after the
compile). Prints one row per frame, spin pattern and lost rotor: the ACAI at hover with that rotor
lost (``vtolftc check``'s verdict) and, per controller, how many of the two loss times (5 s, 10 s)
recovered (completed, settled RMS below 0.1 m) and the largest final yaw error of those [rad].
"""

from __future__ import annotations

import sys
import tempfile

import numpy as np

from vtolftc import load_scenario
from vtolftc.studies import controllability
from vtolftc.studies.campaign import load_spec, read_rows, run_campaign


def main() -> int:
    if len(sys.argv) > 1:
        folder = sys.argv[1]
    else:
        folder = tempfile.mkdtemp(prefix="multirotor-map-")
        run_campaign(load_spec("multirotor-map"), folder)
    t = read_rows(folder)
    col = {n: np.array(t.column(n).to_pylist(), dtype=object) for n in t.column_names}
    ctrls = list(dict.fromkeys(col["controller"].tolist()))
    rec = (col["status"] == "completed") & np.array([v is not None and v < 0.1 for v in col["pos_err_rms_settled"]])
    print("| frame | spin | lost | ACAI [N, N m] | verdict | " + " | ".join(ctrls) + " |")
    print("|---|---|---|---|---|" + "---|" * len(ctrls))
    for layout in dict.fromkeys(col["param.vehicle.layout"].tolist()):
        for spin in dict.fromkeys(col["param.vehicle.spin"].tolist()):
            scn = load_scenario("hexa-fault", [f"vehicle.layout='{layout}'", f"vehicle.spin='{spin}'"])
            table = {c.lost: c for c in controllability.of_scenario(scn)}
            for j in sorted(set(col["param.faults.rotor_index"].tolist())):
                cell = (col["param.vehicle.layout"] == layout) & (col["param.vehicle.spin"] == spin)
                cell &= col["param.faults.rotor_index"] == j
                c = table[(j + 1,)]
                parts = []
                for name in ctrls:
                    sel = cell & (col["controller"] == name)
                    ok = rec[sel]
                    yaw = [abs(v) for v, r in zip(col["yaw_err_final"][sel], ok, strict=True) if r]
                    parts.append(f"{int(ok.sum())}/{int(sel.sum())}" + (f" ({max(yaw):.2g})" if yaw else ""))
                print(f"| {layout} | {spin} | {j + 1} | {c.acai:.3g} | {c.verdict} | " + " | ".join(parts) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
