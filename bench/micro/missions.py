"""A plan's mission files, as the clients and the ground truth see them.

    python -m bench.micro.missions [--scene town] [--gsd 0.02] [--out RUN]

Plans the scene with the paper's planner, `sgpg`, as its results were measured (default settings otherwise), then reports: every sortie's calibrated energy
against the budget; per client, the files with their waypoints (MAVLink items for QGC) and photos;
the smallest distance of every file's flown polyline (read back from the file) to the GT mesh; and
whether MAVSDK's QGroundControl importer reads every item of every .plan as written and a MAVSDK
autopilot on loopback accepts each upload. Writes bench/results/missions_SCENE.json.
"""

from __future__ import annotations

import argparse
import json
import socket
import tempfile
import threading
from pathlib import Path

import numpy as np

from bench.common import write
from eval.cli import main as sgpg


def _gt_clearance(run: Path) -> dict:
    from sgpg.contract.records import PlanRecord, SceneRecord
    from sgpg.geometry.raycast import Raycaster
    from sgpg.mission import mission_checks
    from sgpg.site.proxy import read_mesh

    plan = PlanRecord.from_json(run / "plan.json")
    scene = SceneRecord.from_folder(run / "scene")
    gt = Raycaster(read_mesh(scene.gt_path(run / "scene")))
    return {c["file"]: round(c["clearance_m"], 3) for c in mission_checks(run / "mission", plan, scene, gt)}


def _same(it, w: dict, k: int) -> bool:
    p = [np.nan if v is None else float(v) for v in w["params"]]
    xy = (round(p[4] * 1e7), round(p[5] * 1e7)) if w["frame"] in (0, 3) else (int(p[4]), int(p[5]))
    return ((it.seq, it.command, it.frame) == (k, w["command"], w["frame"]) and (it.x, it.y) == xy
            and np.allclose([it.param1, it.param2, it.param3, it.param4, it.z], p[:4] + [p[6]], atol=1e-3, equal_nan=True))


def _mavsdk(files: list[Path]) -> dict:
    import mavsdk
    from mavsdk.plugins.mission_raw import MissionRaw
    from mavsdk.plugins.mission_raw_server import MissionRawServer

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    ap = mavsdk.Mavsdk(mavsdk.Configuration.create_with_component_type(mavsdk.ComponentType.AUTOPILOT))
    ap.add_any_connection(f"udpout://127.0.0.1:{port}")
    server = MissionRawServer(ap.server_component())
    got, done = {}, threading.Event()
    server.subscribe_incoming_mission(lambda r, plan, ud: (got.update(n=len(plan.mission_items)), done.set()))
    gcs = mavsdk.Mavsdk(mavsdk.Configuration.create_with_component_type(mavsdk.ComponentType.GROUND_STATION))
    gcs.add_any_connection(f"udpin://127.0.0.1:{port}")
    raw = MissionRaw(gcs.first_autopilot(10.0))
    out = {}
    for f in files:
        written = json.loads(f.read_text())["mission"]["items"]
        items = raw.import_qgroundcontrol_mission(str(f)).mission_items
        same = len(items) == len(written) and all(_same(it, w, k) for k, (it, w) in enumerate(zip(items, written)))
        done.clear()
        raw.upload_mission(items)
        uploaded = done.wait(10.0) and got.get("n") == len(items)
        out[f.name] = {"items": len(items), "imported_as_written": bool(same), "uploaded": bool(uploaded)}
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default="town")
    ap.add_argument("--gsd", type=float, default=0.02)
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()
    run = args.out or Path(tempfile.mkdtemp(prefix="bench_missions_")) / args.scene
    if sgpg(["-q", "plan", "--scene", args.scene, "--gsd", str(args.gsd), "--planner", "sgpg", "--out", str(run)]) != 0:
        raise SystemExit("planning failed")
    plan = json.loads((run / "plan.json").read_text())
    index = json.loads((run / "mission" / "index.json").read_text())
    gt = _gt_clearance(run)
    files = [f | {"min_clearance_to_gt_m": gt[f["file"]]} for f in index["files"]]
    qgc = sorted((run / "mission").glob("*.plan"))
    write(f"missions_{args.scene}", {
        "scene": args.scene, "gsd_m": args.gsd, "viewpoints": len(plan["route"]),
        "sorties": [{"id": s["id"], "viewpoints": s["viewpoints"], "energy_wh": s["energy_j"] / 3600,
                     "budget_wh": s["budget_j"] / 3600, "flight_time_s": s["flight_time_s"]} for s in plan["sorties"]],
        "files": files, "min_clearance_to_gt_m": min(gt.values()), "mavsdk": _mavsdk(qgc)})


if __name__ == "__main__":
    main()
