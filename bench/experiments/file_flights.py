"""Fly the files: every mission file of town at 5 cm (548 Wh and 90 Wh batteries) flown in the simulator as
its client would (sim.file_flight: the file's waits, speeds, turns, gimbal and triggers, not the plan), in wind
and gusts, over several flight seeds.

    python -m bench.experiments.file_flights [--out DIR] [--workers 2] [--seeds 0,1]

The plans come from bench/experiments/specs/file_flights.toml (the sweep machinery). Flights record poses only
(FlightConfig.poses_only: no rendering; what is measured here is energy, time and where the photos are taken).
Per client: files flown, crashes, photos taken of those the files command, the least battery share left at
landing against the reserve, the largest measured energy against the sortie's sizing (whole sorties only:
a sortie split for a client's waypoint limit was cut again), skipped gimbal commands, and the photos' position
and attitude errors against the planned viewpoints. Writes bench/results/file_flights.json.
"""

from __future__ import annotations

import argparse
import json
import tempfile
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from bench.common import RESULTS, run_spec, write, yes
from sgpg.contract.status import Outcome

CLIENTS = ("qgc-px4", "qgc-ardupilot", "dji", "litchi")


def _fly(job: tuple[str, str, int]) -> dict:
    from dataclasses import replace

    from sim.config import FlightConfig
    from sim.file_flight import fly_run_file

    run, name, seed = job
    out = Path(run) / "mission_flights" / f"{Path(name).stem}_seed{seed}"
    s, _ = fly_run_file(Path(run), Path(run) / "mission" / name, out, replace(FlightConfig(), poses_only=True, seed=seed))
    return s | {"run": Path(run).name}


def _client_row(rows: list[dict]) -> dict:
    sized = [r for r in rows if "energy_ratio_to_sized" in r]
    err = {k: [r["errors"][k] for r in rows if r["errors"][k]["max"] is not None] for k in ("position_m", "yaw_deg", "pitch_deg")}
    return {"files_flown": len(rows), "crashed": sum(r["status"] != "ok" for r in rows),
            "photos": sum(r["photos"] for r in rows), "photos_in_files": sum(r["photos_in_file"] for r in rows),
            "gimbal_commands_skipped": sum(r["gimbal_commands_skipped"] for r in rows),
            "photos_unsettled": sum(r["errors"]["unsettled"] for r in rows),
            "least_left_share": min((r["left_share"] for r in sized), default=None),
            "reserve": sized[0]["reserve"] if sized else None,
            "all_above_reserve": all(r["above_reserve"] for r in sized),
            "max_energy_ratio_to_sized": max((r["energy_ratio_to_sized"] for r in sized), default=None),
            "whole_sortie_files": len(sized),
            **{f"{k}_p95_max": max((e["p95"] for e in v), default=None) for k, v in err.items()},
            **{f"{k}_max": max((e["max"] for e in v), default=None) for k, v in err.items()}}


def summary_rows(load) -> list[tuple[str, str, str, str, str]]:
    r = load("file_flights")
    if not r:
        return []
    out = []
    for c, row in r["clients"].items():
        ok = (row["crashed"] == 0 and row["all_above_reserve"] and row["photos"] == row["photos_in_files"]
              and (row["max_energy_ratio_to_sized"] or 0) <= 1.0)
        out.append(("file_flights", f"town 5 cm, {c} files flown as written ({row['files_flown']} flights)",
                    "no crash, every photo, above reserve, within the sizing",
                    f"{row['photos']}/{row['photos_in_files']} photos, least left {100 * row['least_left_share']:.0f}% "
                    f"(reserve {100 * row['reserve']:.0f}%), energy <= {100 * row['max_energy_ratio_to_sized']:.0f}% of "
                    f"sized, photo position p95 <= {100 * row['position_m_p95_max']:.0f} cm, heading p95 <= "
                    f"{row['yaw_deg_p95_max']:.2f} deg", yes(ok)))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=None, help="keep the runs here (default: a temporary folder)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seeds", default="0,1", help="flight seeds, comma-separated")
    ap.add_argument("--clients", default=",".join(CLIENTS), help="fly only these clients' files (the stored result's "
                    "other clients are kept)")
    args = ap.parse_args()
    clients = args.clients.split(",")
    root = args.out or Path(tempfile.mkdtemp(prefix="bench_file_flights_"))
    seeds = [int(s) for s in args.seeds.split(",")]
    jobs, plans = [], []
    for name, folder, row in run_spec("file_flights", root, args.workers):
        if not Outcome.of(row["status"]).ok:
            raise SystemExit(f"run {name} failed: {row['status']}")
        index = json.loads((folder / "mission" / "index.json").read_text())
        files = [r["file"] for r in index["files"] if _client(r["client"]) in clients]
        plans.append({"run": name, "battery_wh": row.get("plan.planner.battery.capacity_wh"),
                      "sorties": index["sorties"], "files": len(files)})
        jobs += [(str(folder), f, s) for f in files for s in seeds]
    with ProcessPoolExecutor(args.workers) as pool:
        flights = list(pool.map(_fly, jobs))
    by_client = {c: [f for f in flights if f["client"] == c] for c in CLIENTS}
    rows = {c: _client_row(r) for c, r in by_client.items() if r}
    for c, r in rows.items():
        print(c, json.dumps(r), flush=True)
    kept = {}
    old = RESULTS / "file_flights.json"
    if set(clients) != set(CLIENTS) and old.is_file():
        prev = json.loads(old.read_text())
        kept = {"clients": {c: v for c, v in prev["clients"].items() if c not in clients},
                "flights": [f for f in prev["flights"] if f["client"] not in clients]}
    flat = [{k: v for k, v in f.items() if k != "errors"} | {"position_p95_m": f["errors"]["position_m"]["p95"]}
            for f in flights]
    write("file_flights", {"spec": "bench/experiments/specs/file_flights.toml", "seeds": seeds, "plans": plans,
                           "clients": kept.get("clients", {}) | rows, "flights": kept.get("flights", []) + flat,
                           "flown_in_this_run": clients})


def _client(name: str) -> str:
    """index.json's client names as the flights report them (dji-wpml-m300 -> dji)."""
    return "dji" if name.startswith("dji") else name


if __name__ == "__main__":
    main()
