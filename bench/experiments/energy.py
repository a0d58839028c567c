"""The energy model's calibration and the photo delay, measured by flying plans in the simulator.

    python -m bench.experiments.energy [--out DIR] [--workers 2]

The experiment is bench/experiments/specs/energy.toml (scenes, GSD, batteries), run by the sweep machinery.
For each scene and battery: plan, fly every sortie (battery swapped at home), and compare each
sortie's measured energy with its uncalibrated model energy (Eq. 6 powers over the flight's speeds,
take-off and landing included): the ratio is what `--energy-factor` must cover (sgpg.route.sorties uses
the largest measured, rounded up). Also the share of each battery left at landing (must stay above
the reserve) and the time from the gimbal command to the shot at the 50th/95th/100th percentile,
which the mission files' photo delay must cover (sgpg.mission.config). Writes
bench/results/energy.json.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from bench.common import machine, spec_main, write
from sgpg.contract.status import Outcome


def _flight(scene: str, run: Path) -> dict:
    """One flown plan: each sortie's measured energy against its model energy, and the gimbal-to-shot times."""
    plan = json.loads((run / "plan.json").read_text())
    summary = json.loads((run / "flight" / "summary.json").read_text())
    captures = json.loads((run / "flight" / "captures.json").read_text())
    model = {s["id"]: s["energy_eq6_j"] for s in plan["sorties"]}
    sorties = [{"sortie": u["sortie"], "measured_j": u["energy_j"], "model_j": model[u["sortie"]],
                "ratio_measured_to_model": u["energy_j"] / model[u["sortie"]], "planned_j": u["planned_energy_j"],
                "left_share": u["left_share"]} for u in summary["sorties"]]
    settle = np.array([c["gimbal_to_shot_s"] for c in captures])
    return {"scene": scene, "gsd_m": plan["gsd_m"], "battery_wh": plan["config"]["battery"]["capacity_wh"],
            "viewpoints": len(plan["route"]), "status": summary["status"], "sorties": sorties,
            "gimbal_to_shot_s": {"p50": float(np.percentile(settle, 50)), "p95": float(np.percentile(settle, 95)),
                                 "max": float(settle.max())}}


def main() -> None:
    _, runs = spec_main(__doc__, "energy")
    flights = []
    for name, folder, row in runs:
        if not Outcome.of(row["status"]).ok:
            raise SystemExit(f"run {name} failed: {row['status']}")
        flights.append(_flight(Path(str(row["scene"])).name, folder))
        print(json.dumps(flights[-1]), flush=True)
    ratios = [s["ratio_measured_to_model"] for f in flights for s in f["sorties"]]
    left = [s["left_share"] for f in flights for s in f["sorties"]]
    settle = [f["gimbal_to_shot_s"]["max"] for f in flights]
    write("energy", {"benchmark": "energy", "machine": machine(), "spec": "bench/experiments/specs/energy.toml",
                     "flights": flights, "ratio_measured_to_model": {"min": min(ratios), "max": max(ratios)},
                     "least_battery_left_share": min(left), "gimbal_to_shot_max_s": max(settle)})


if __name__ == "__main__":
    main()
