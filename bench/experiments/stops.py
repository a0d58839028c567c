"""The photo stop's settle wait (sgpg.route.energy.SETTLE_S), measured by flying plans in the simulator.

    python -m bench.experiments.stops [--out DIR] [--workers 2]

The experiment is bench/experiments/specs/stops.toml: mini and town at 5 cm, flown in wind and gusts with a
long (8 s) wait after each gimbal command, two flight seeds. At every stop the simulator watches its settle
rule (sim.config: position within 5 cm, speed under 5 cm/s, heading within 0.5 deg, gimbal within 0.3 deg, all
held 0.3 s) and records when it was first met, counted from the end of the gimbal's tilt. The settle wait
must cover that at the 95th percentile: the result lists the 50th/95th/99th percentiles and the maximum, and
the share of stops that a given wait would have shot unsettled. Writes bench/results/stops.json.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from bench.common import spec_main, write
from sgpg.contract.status import Outcome

WAITS = (1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 4.5, 5.0, 6.0)


def _after_gimbal(run: Path) -> tuple[np.ndarray, int]:
    """Seconds from the end of the gimbal's tilt to the settle rule being met, at each stop; and how many
    stops never met it within the wait."""
    captures = json.loads((run / "flight" / "captures.json").read_text())
    t = [c["gimbal_to_settled_s"] - c["gimbal_s"] for c in captures if c.get("gimbal_to_settled_s") is not None]
    return np.maximum(np.array(t, float), 0.0), sum(c.get("gimbal_to_settled_s") is None for c in captures)


def _row(scene: str, seed, t: np.ndarray, never: int) -> dict:
    q = {f"p{p}": round(float(np.percentile(t, p)), 3) for p in (50, 95, 99)}
    n = len(t) + never
    unsettled = {f"{w:g}": round((int((t > w).sum()) + never) / n, 4) for w in WAITS}
    return {"scene": scene, "flight_seed": seed, "stops": n, "never_settled": never, **q, "max": round(float(t.max()), 3),
            "unsettled_share_at_wait_s": unsettled}


def summary_rows(load) -> list[tuple[str, str, str, str, str]]:
    """This benchmark's row of the results table, from its stored result."""
    from bench.common import yes
    from sgpg.route.energy import SETTLE_S

    r = load("stops")
    if not r:
        return []
    a = r["all"]
    return [("stops", "settle rule met after the gimbal's tilt, mini and town 5 cm in wind (p50 / p95 / max)",
             f"<= the {SETTLE_S:g} s settle wait at p95", f"{a['p50']:.2f} / {a['p95']:.2f} / {a['max']:.2f} s over "
             f"{a['stops']} stops; {100 * a['unsettled_share_at_wait_s'].get(f'{SETTLE_S:g}', float('nan')):.1f}% unsettled "
             f"at {SETTLE_S:g} s", yes(a["p95"] <= SETTLE_S))]


def main() -> None:
    _, runs = spec_main(__doc__, "stops")
    rows, pooled, never_all = [], [], 0
    for name, folder, row in runs:
        if not Outcome.of(row["status"]).ok:
            raise SystemExit(f"run {name} failed: {row['status']}")
        t, never = _after_gimbal(folder)
        rows.append(_row(Path(str(row["scene"])).name, row.get("flight.seed"), t, never))
        pooled.append(t)
        never_all += never
        print(json.dumps(rows[-1]), flush=True)
    write("stops", {"spec": "bench/experiments/specs/stops.toml", "flights": rows,
                    "all": _row("all", None, np.concatenate(pooled), never_all)})


if __name__ == "__main__":
    main()
