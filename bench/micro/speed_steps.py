"""Speed settings of issue 16, each against its old value in the same process, on a finished run:

    python -m bench.micro.speed_steps flight --run RUN [--steps 0.005,0.01]
    python -m bench.micro.speed_steps dense --run RUN [--scales 1,0.75,0.5]
    python -m bench.micro.speed_steps refs --run RUN [--covers 0,1,2,3] [--cells 20]

- flight: flies RUN's plan again at each physics step (s) into a scratch folder; wall time, flown
  time and energy, tracking errors, unsettled captures. Writes bench/results/flight_step_SCENE.json.
- dense: dense stereo on RUN's sparse model with the images resized by each factor (1 = the default,
  full size; the rest is what `reconstruct.dense.max_gsd_m` chooses for fine GSDs), then precision,
  recall and F at 0.1 m against the GT as the evaluate stage scores them. Writes
  bench/results/dense_scale_SCENE.json.
- refs: the same with every reference (cover 0) against the subsets `reference_cover` chooses
  (eval.reconstruction.dense_refs). Writes bench/results/dense_refs_SCENE.json.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from bench.common import write


def flight(run: Path, steps: list[float]) -> list[dict]:
    from sgpg.contract.records import PlanRecord
    from sim.config import FlightConfig
    from sim.flight import fly

    plan = PlanRecord.from_json(run / "plan.json")
    rows = []
    for dt in steps:
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            fly(plan, run / "scene", Path(tmp) / "flight", FlightConfig(timestep_s=dt))
            wall = time.perf_counter() - t0
            s = json.loads((Path(tmp) / "flight" / "summary.json").read_text())
        rows.append({"timestep_s": dt, "wall_s": wall, **{k: s[k] for k in (
            "status", "captures", "flight_time_s", "energy_j", "max_tracking_error_m", "mean_tracking_error_m",
            "not_settled", "real_time_factor")}})
        print(rows[-1], flush=True)
    return rows


def dense(run: Path, variants: list[dict]) -> list[dict]:
    """Dense stereo on RUN's sparse model once per variant ({"scale": s} or {"reference_cover": n,
    "reference_cell_gsd": c}), each scored against the GT at 0.1 m as the evaluate stage scores it."""
    import pycolmap

    import eval.reconstruction.dense as ed
    from eval.scoring.evaluate import _read_ply
    from eval.scoring.metrics import MetricsConfig, compare, scene_ground_truth
    from sgpg.contract.paths import RunPaths
    from sgpg.contract.records import PlanRecord, read_json_file
    from sgpg.geometry.camera import Camera

    paths = RunPaths(run)
    camera = Camera.from_dict(PlanRecord.from_json(paths.plan_json).camera)
    rec = pycolmap.Reconstruction(paths.sparse)
    gsd = read_json_file(paths.recon_summary)["sfm"]["mean_gsd_m"]
    mc = MetricsConfig()
    gt = scene_ground_truth(paths.scene, mc)
    rows = []
    for v in variants:
        s = v.get("scale", 1.0)
        # the factor is forced here (max_gsd_m picks only powers of two); the voxel follows it as in the stage
        cfg = ed.DenseConfig(voxel_m=max(0.01, gsd / s), **{k: x for k, x in v.items() if k != "scale"})
        original, ed.stereo_scale = ed.stereo_scale, (lambda c, g, s=s: s)
        try:
            with tempfile.TemporaryDirectory() as tmp:
                res = ed.run_dense(rec, paths.images, camera.K, Path(tmp) / "dense.ply", cfg, gsd_m=gsd)
                m = compare(_read_ply(Path(tmp) / "dense.ply"), gt, mc)
        finally:
            ed.stereo_scale = original
        rows.append({**v, "dense_s": res.seconds, "n_points": res.n_points, "n_references": res.n_references,
                     **{f"{k}_0.1": m[k]["0.1"] for k in ("precision", "recall", "fscore")}})
        print(rows[-1], flush=True)
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("what", choices=("flight", "dense", "refs"))
    ap.add_argument("--run", type=Path, required=True, help="a finished run folder")
    ap.add_argument("--steps", default="0.005,0.01", help="flight: physics steps, s")
    ap.add_argument("--scales", default="1,0.75,0.5", help="dense: image scales")
    ap.add_argument("--covers", default="0,1,2,3", help="refs: reference_cover values (0: every reference)")
    ap.add_argument("--cells", default="20", help="refs: reference_cell_gsd values")
    ap.add_argument("--name", help="results file name (default by what and the run's scene)")
    a = ap.parse_args()
    scene = json.loads((a.run / "scene" / "scene.json").read_text()).get("name", a.run.name)
    if a.what == "flight":
        rows = flight(a.run, [float(x) for x in a.steps.split(",")])
        write(f"flight_step_{scene}", {"run": str(a.run), "rows": rows})
    elif a.what == "dense":
        rows = dense(a.run, [{"scale": float(x)} for x in a.scales.split(",")])
        write(f"dense_scale_{scene}", {"run": str(a.run), "rows": rows})
    else:
        covers, cells = [int(x) for x in a.covers.split(",")], [float(x) for x in a.cells.split(",")]
        variants = [{"reference_cover": 0}] if 0 in covers else []        # every reference: no cells
        variants += [{"reference_cover": n, "reference_cell_gsd": c} for n in covers if n for c in cells]
        rows = dense(a.run, variants)
        write(a.name or f"dense_refs_{scene}", {"run": str(a.run), "rows": rows})


def summary_rows(load) -> list[tuple[str, str, str, str, str]]:
    """This benchmark's rows of the results table (benchmark, measure, target, measured, met), from its stored
    results; load(name): a result of bench/results or None."""
    out = []
    for name, key, unit in (("flight_step_mini", "timestep_s", "step {:g} s"), ("dense_scale_zhlp", "scale", "scale {:g}")):
        d = load(name)
        if d:
            text = "; ".join(f"{unit.format(r[key])}: {r.get('wall_s', r.get('dense_s')):.0f} s, "
                             + (f"energy {r['energy_j'] / 1e3:.0f} kJ" if "energy_j" in r else f"F {100 * r['fscore_0.1']:.2f}%")
                             for r in d["rows"])
            out.append(("speed", "mini: flying 87 views" if key == "timestep_s" else "zhlp 2 cm 45-45: dense stereo",
                        "-", text, "-"))
    return out


if __name__ == "__main__":
    main()
