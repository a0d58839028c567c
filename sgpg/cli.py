"""The `sgpg` command line. It only parses, wires stages and reports; the stages live in the packages.

Errors from the library become one line on stderr and exit code 2; an unexpected crash exits 3.
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

import numpy as np

from sgpg.constants import PLANNERS
from sgpg.errors import SgpgError

PLANNER_HELP = "planner (default sgpg; sgpg-v1: polygon and line views only, the paper's overlap study)"

log = logging.getLogger("sgpg")


class Progress:
    """A tqdm bar driven by (done, total, label) callbacks from library code."""

    def __init__(self, desc: str, enabled: bool = True):
        self.desc, self.enabled, self.bar = desc, enabled, None

    def __call__(self, done: int, total: int, label: str = "") -> None:
        if not self.enabled:
            return
        from tqdm import tqdm

        if self.bar is None or self.bar.total != total:
            self.close()
            self.bar = tqdm(total=total, desc=f"{self.desc} {label}".strip(), unit="step", leave=False,
                            file=sys.stderr)
        self.bar.n = done
        self.bar.refresh()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None


def _origin(text: str) -> tuple[float, float, float]:
    try:
        lat, lon, h = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected LAT,LON,H in degrees and metres, got {text!r}") from None
    if not (-90 <= lat <= 90 and -180 <= lon <= 180):
        raise argparse.ArgumentTypeError(f"latitude/longitude out of range in {text!r}")
    return lat, lon, h


# ---------------------------------------------------------------------------------------------------
def cmd_scene(args: argparse.Namespace) -> int:
    from scenes.build import write_scene
    from scenes.catalog import DESCRIPTIONS, get_spec

    if args.list:
        for name, text in DESCRIPTIONS.items():
            print(f"{name:8s} {text}")
        return 0
    if args.out is None:
        raise SgpgError("--out DIR is required (the folder that becomes the scene)")
    if args.from_mesh:
        from scenes.importer import spec_from_mesh

        spec = spec_from_mesh(Path(args.from_mesh), args.name, args.units, not args.no_size_check,
                              args.origin or (0.0, 0.0, 0.0), args.seed)
    else:
        if not args.name:
            raise SgpgError("give a scene NAME (see --list) or --from-mesh FILE")
        spec = get_spec(args.name, args.seed, **({"area_m2": args.area} if args.area else {}))
        if args.area and args.name != "campus":
            raise SgpgError("--area applies to the campus scene only")
        if args.origin:
            spec.origin = args.origin
    bar = Progress(f"scene {spec.name}", not args.quiet)
    try:
        result = write_scene(spec, Path(args.out), overwrite=args.overwrite, progress=bar, atlas_px=args.atlas_px)
    finally:
        bar.close()
    print(f"scene {spec.name} -> {result.path}: {result.n_gt_faces} GT faces, "
          f"{len(result.texture_px)} textures of {result.texture_px[0] if result.texture_px else 0} px, "
          f"proxies " + ", ".join(f"{k} {v}" for k, v in result.proxy_faces.items()) + " faces, "
          f"{sum(result.seconds.values()):.1f} s")
    return 0


def cmd_plan(args: argparse.Namespace) -> int:
    from sgpg.camera import get_camera
    from sgpg.geometry_stage import GeometryConfig, load_scene_proxy, run_geometry

    camera = get_camera(args.camera)
    mesh, ground_z = load_scene_proxy(Path(args.scene), args.proxy)
    forward, side = args.overlap
    gcfg = GeometryConfig(args.gsd, forward, side, max_altitude_m=args.max_altitude)
    if args.stage == "primitives":
        bar = Progress("geometry", not args.quiet)
        try:
            geo = run_geometry(mesh, camera, gcfg, ground_z, progress=bar)
        finally:
            bar.close()
        _report_geometry(geo, args)
        return 0
    from sgpg.planner import PlanConfig, plan_to_dir

    cfg = PlanConfig(geometry=gcfg, camera=args.camera, proxy=args.proxy, planner=args.planner, seed=args.seed,
                     timings=not args.no_timings, compare_solver=None if args.no_compare else "ortools")
    bar = Progress("plan", not args.quiet)
    try:
        result = plan_to_dir(Path(args.scene), cfg, Path(args.out), progress=bar, overwrite=args.overwrite,
                             rerun_path=args.rerun)
    finally:
        bar.close()
    m = result.metrics
    print(f"plan -> {args.out}/plan.json: {m['n_viewpoints']} viewpoints, {m['path_length_m']:.0f} m, "
          f"{m['flight_time_s']:.0f} s, {m['energy_j'] / 1000:.1f} kJ, reconstructable "
          f"{100 * m['reconstructable_fraction']:.1f}%, planned in {m['planning_time_s']:.1f} s")
    return 0


def _report_geometry(geo, args) -> None:
    from sgpg.viz import overview_png, save_geometry_recording

    c = geo.counts()
    print("geometry: " + ", ".join(f"{k} {v}" for k, v in c.items()))
    print("seconds: " + ", ".join(f"{k[:-2]} {v:.3f}" for k, v in geo.seconds.items()))
    if args.rerun:
        save_geometry_recording(Path(args.rerun), geo)
        print(f"rerun recording -> {args.rerun}")
    if args.out:
        Path(args.out).mkdir(parents=True, exist_ok=True)
        png = Path(args.out) / "primitives.png"
        overview_png(png, geo)
        print(f"overview -> {png}")


def _overlap(text: str) -> tuple[float, float]:
    """F (both), or FORWARD,SIDE, or FORWARD-SIDE in percent or fractions: 0.53, 53, 66-33, 0.66,0.33."""
    parts = text.replace("-", ",").split(",")
    try:
        vals = [float(p) for p in parts]
    except ValueError:
        raise argparse.ArgumentTypeError(f"overlap must be F or FORWARD,SIDE, got {text!r}") from None
    vals = [v / 100 if v > 1 else v for v in vals]
    if len(vals) == 1:
        vals = vals * 2
    if len(vals) != 2 or not all(0 < v < 1 for v in vals):
        raise argparse.ArgumentTypeError(f"overlap must lie inside (0, 1) (or 0-100 %), got {text!r}")
    return vals[0], vals[1]


def cmd_overlap(args: argparse.Namespace) -> int:
    from sgpg.camera import Camera, get_camera
    from sgpg.overlap import line_reconstructable_range, optimal_overlap

    custom = [args.width, args.height, args.focal_mm, args.pixel_um]
    if any(v is not None for v in custom):
        if not all(v is not None for v in custom):
            raise SgpgError("give all of --width --height --focal-mm --pixel-um, or --camera PRESET")
        camera = Camera.from_sensor(args.width, args.height, args.focal_mm, args.pixel_um)
    else:
        camera = get_camera(args.camera)
    r = optimal_overlap(camera)
    if not r.feasible:
        print(f"no overlap in 0.66..0.33 keeps H >= HT over S for {camera.name} (min H {r.h_min:.3f} at 0.66)")
        return 1
    lo, hi = line_reconstructable_range(camera, r.forward, r.side)
    print(f"camera {camera.name}: {camera.width}x{camera.height} px, f {camera.fx:.1f} px, "
          f"HFOV {np.degrees(camera.hfov):.1f} deg")
    print(f"optimal overlap: forward {r.forward:.2f}, side {r.side:.2f}")
    print(f"H over S: min {r.h_min:.3f}, mean {r.h_mean:.3f} (HT 1.30)")
    print(f"line primitives reconstructable for dihedral angles {lo:.0f}..{hi:.0f} deg at this overlap")
    return 0


def _triple(text: str) -> tuple[float, float, float]:
    try:
        vals = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected X,Y,Z numbers, got {text!r}") from None
    if len(vals) == 1:
        vals = vals * 3
    if len(vals) != 3:
        raise argparse.ArgumentTypeError(f"expected one or three numbers, got {text!r}")
    return vals


def cmd_fly(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from sim.flight import FlightConfig, fly
    from sim.params import Realism

    realism = Realism.clean() if args.clean else Realism()
    if args.wind is not None:
        realism = replace(realism, wind_ms=args.wind)
    if args.gusts is not None:
        realism = replace(realism, gust_sigma_ms=args.gusts)
    if args.rtk_noise is not None:
        realism = replace(realism, rtk_sigma_m=args.rtk_noise)
    cfg = FlightConfig(seed=args.seed, realism=realism, write_depth=args.debug_depth)
    bar = Progress("fly", not args.quiet)
    try:
        s = fly(Path(args.run), cfg, progress=bar, overwrite=args.overwrite)
    finally:
        bar.close()
    print(f"flight {s.status}: {s.captures}/{s.planned} captures, {s.flight_time_s:.0f} s, {s.energy_j / 1000:.1f} kJ, "
          f"tracking error at the shutter mean {100 * s.mean_tracking_error_m:.1f} cm max "
          f"{100 * s.max_tracking_error_m:.1f} cm, real-time x{s.real_time_factor:.0f}, render {s.render_fps:.1f} fps")
    if s.status != "ok":
        print(f"sgpg: error: flight {s.status} at {s.crash_location}", file=sys.stderr)
        return 1
    return 0


def _run_config(args: argparse.Namespace):
    from eval.harness import RunConfig

    forward, side = args.overlap
    return RunConfig(scene=str(args.scene), proxy=args.proxy, planner=args.planner, gsd_m=args.gsd, forward=forward,
                     side=side, camera=args.camera, seed=args.seed, rerun=args.rerun, clean_flight=args.clean,
                     compare_solver=args.compare, dense_max_images=args.dense_max_images)


def _print_metrics(m: dict) -> None:
    print(f"status: {m.get('status')}; images {m.get('n_registered')}/{m.get('n_images')} registered")
    if m.get("precision"):
        print("threshold  precision  recall  F-score")
        for d in m["precision"]:
            print(f"{d:>8s} m  {100 * m['precision'][d]:8.1f}%  {100 * m['recall'][d]:5.1f}%  {100 * m['fscore'][d]:6.1f}%")
        if m.get("precision_90_m") is not None:
            print(f"90% distances: precision {m['precision_90_m']:.3f} m, recall {m['recall_90_m']:.3f} m")


def cmd_run(args: argparse.Namespace) -> int:
    from eval.harness import Run

    run = Run(Path(args.out), _run_config(args), overwrite=args.overwrite)
    bar = Progress("run", not args.quiet)
    run.progress = bar
    try:
        m = run.execute()
    finally:
        bar.close()
    if run.skipped:
        print(f"skipped (up to date): {', '.join(run.skipped)}")
    print("stage seconds: " + ", ".join(f"{k} {v:.0f}" for k, v in run.timings.items()))
    _print_metrics(m)
    print(f"report -> {Path(args.out) / 'report.md'}" + (f", recording -> {Path(args.out) / 'run.rrd'}" if args.rerun else ""))
    return 0 if str(m.get("status", "")).startswith("ok") else 1


def cmd_reconstruct(args: argparse.Namespace) -> int:
    from eval.dense import DenseConfig
    from eval.stages import ReconstructConfig, reconstruct_run

    bar = Progress("reconstruct", not args.quiet)
    try:
        s = reconstruct_run(Path(args.run), ReconstructConfig(dense=DenseConfig(max_images=args.dense_max_images)),
                            progress=bar)
    finally:
        bar.close()
    sfm = s["sfm"]
    print(f"reconstruction {s['status']}: {sfm['n_registered']}/{sfm['n_images']} registered, {sfm['n_points']} points, "
          f"reprojection {sfm['reprojection_error_px'] or float('nan'):.3f} px, "
          f"dense {s.get('dense', {}).get('n_points', 0)} points, {s['seconds']:.0f} s (COLMAP log: recon/colmap.log)")
    return 0 if s["status"] == "ok" else 1


def cmd_evaluate(args: argparse.Namespace) -> int:
    from eval.report import write_report
    from eval.stages import evaluate_run

    m = evaluate_run(Path(args.run), recording=not args.no_rerun)
    write_report(Path(args.run))
    _print_metrics(m)
    return 0 if m["status"] == "ok" else 1


def cmd_sweep(args: argparse.Namespace) -> int:
    from eval.harness import RunConfig
    from eval.sweep import expand, parse_list, run_sweep

    lists = {k: parse_list(getattr(args, k), k) for k in ("scene", "proxy", "planner", "gsd", "overlap")}
    base = RunConfig(scene=lists["scene"][0] if lists["scene"] else "mini", camera=args.camera, seed=args.seed,
                     rerun=args.rerun, dense_max_images=args.dense_max_images)
    runs = expand(base, lists)
    print(f"sweep of {len(runs)} runs -> {args.out}")
    bar = Progress("sweep", not args.quiet)
    try:
        rows = run_sweep(Path(args.out), runs, workers=args.workers, ray_address=args.ray_address, progress=bar,
                         until=args.until)
    finally:
        bar.close()
    print((Path(args.out) / "sweep.md").read_text())
    return 0 if all(str(r["status"]).startswith("ok") for r in rows) else 1


def cmd_regress(args: argparse.Namespace) -> int:
    from eval.regress import regress

    ok, text = regress(Path(args.baseline), Path(args.run), update=args.update)
    print(text)
    return 0 if ok else 1


def cmd_demo(args: argparse.Namespace) -> int:
    """The main job on the built-in `mini` scene: scene -> plan -> fly -> reconstruct -> evaluate."""
    ns = argparse.Namespace(scene="mini", proxy="inter", planner="sgpg", gsd=0.05, overlap=(0.53, 0.53),
                            camera="p4rtk_sim", seed=args.seed, rerun=True, clean=False, compare=False,
                            dense_max_images=None, out=args.out, overwrite=False, quiet=args.quiet)
    return cmd_run(ns)


# ---------------------------------------------------------------------------------------------------
def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="sgpg", description="Geometric primitive-guided UAV photography planning "
                                "(SGP-G) with flight simulation and reconstruction evaluation.")
    p.add_argument("-v", "--verbose", action="count", default=0, help="more log output (-v info, -vv debug)")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bars")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    # the same two options after the subcommand (SUPPRESS keeps a value given before it)
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("-v", "--verbose", action="count", default=argparse.SUPPRESS, help="more log output")
    common.add_argument("-q", "--quiet", action="store_true", default=argparse.SUPPRESS, help="no progress bars")

    s = sub.add_parser("scene", parents=[common], help="generate a built-in ground-truth scene or import a mesh",
                       description="Write a scene folder: textured GT mesh, proxies box/coarse/inter, scene.json.")
    s.add_argument("name", nargs="?", help="built-in scene name (mini, zhlp, town, school, campus)")
    s.add_argument("--out", type=Path, help="folder that becomes the scene (created; must be empty)")
    s.add_argument("--list", action="store_true", help="list the built-in scenes and exit")
    s.add_argument("--seed", type=int, default=0, help="random seed of the generator (default 0)")
    s.add_argument("--area", type=float, help="campus only: site area in m^2 (1,000..250,000)")
    s.add_argument("--from-mesh", metavar="FILE", help="import FILE (OBJ/PLY/GLB/STL) as the GT instead")
    s.add_argument("--units", default="m", choices=["m", "cm", "mm", "km", "ft"],
                   help="units of the imported mesh (default m)")
    s.add_argument("--no-size-check", action="store_true",
                   help="accept an imported mesh whose size looks like the wrong units")
    s.add_argument("--origin", type=_origin, metavar="LAT,LON,H",
                   help="geodetic position of the local origin (for mission export)")
    s.add_argument("--atlas-px", type=int, default=2048, help="texture atlas size in pixels (default 2048)")
    s.add_argument("--overwrite", action="store_true", help="replace an existing non-empty --out folder")
    s.set_defaults(func=cmd_scene)

    pl = sub.add_parser("plan", parents=[common], help="plan a photographic mission on a scene's proxy",
                        description="SGP-G planning: SDSM, primitives, viewpoints, optimisation, route, "
                                    "mission files. Writes OUT/plan.json and OUT/mission/.")
    pl.add_argument("--scene", required=True, help="scene folder (with scene.json)")
    pl.add_argument("--proxy", default="inter", choices=["box", "coarse", "inter"], help="proxy to plan on (default inter)")
    pl.add_argument("--gsd", type=float, default=0.02, help="ground sample distance in m/px (default 0.02)")
    pl.add_argument("--overlap", type=_overlap, default=(0.53, 0.53),
                    help="forward and side overlap: F, or FORWARD,SIDE, fractions or percent (default 0.53)")
    pl.add_argument("--camera", default="p4rtk_sim", help="camera preset (default p4rtk_sim)")
    pl.add_argument("--planner", default="sgpg", choices=list(PLANNERS),
                    help=PLANNER_HELP)
    pl.add_argument("--seed", type=int, default=0, help="random seed for the route search (default 0)")
    pl.add_argument("--max-altitude", type=float, default=120.0, help="altitude limit above ground, m (default 120)")
    pl.add_argument("--stage", default="all", choices=["all", "primitives"],
                    help="'primitives' stops after viewpoint placement and only writes pictures")
    pl.add_argument("--rerun", type=Path, help="also write a rerun recording (.rrd) of the planner's geometry")
    pl.add_argument("--out", type=Path, help="run folder for plan.json and mission/ (pictures with --stage primitives)")
    pl.add_argument("--overwrite", action="store_true", help="replace an existing plan in --out")
    pl.add_argument("--no-timings", action="store_true",
                    help="write 0 for wall-clock times, so that the same inputs give a byte-identical plan.json")
    pl.add_argument("--no-compare", action="store_true", help="skip the OR-Tools comparison tour (saves ~5 s)")
    pl.set_defaults(func=cmd_plan)

    ov = sub.add_parser("overlap", parents=[common], help="optimal forward/side overlap of a camera (Eq. 4)",
                        description="Solve the paper's 9-view overlap model for a camera; prints the overlap "
                                    "as fractions and the min/mean H over the central region.")
    ov.add_argument("--camera", default="p4rtk", help="camera preset (default p4rtk)")
    ov.add_argument("--width", type=int, help="image width in pixels (custom camera)")
    ov.add_argument("--height", type=int, help="image height in pixels (custom camera)")
    ov.add_argument("--focal-mm", type=float, help="focal length in mm (custom camera)")
    ov.add_argument("--pixel-um", type=float, help="pixel size in micrometres (custom camera)")
    ov.set_defaults(func=cmd_overlap)

    fl = sub.add_parser("fly", parents=[common], help="fly RUN/plan.json in the simulator and take the pictures",
                        description="pybullet quadrotor with a stabilised gimbal flies the plan in RUN/scene and "
                                    "writes RUN/flight/ (images, captures.json, telemetry.csv).")
    fl.add_argument("--run", required=True, help="run folder with plan.json and scene/")
    fl.add_argument("--wind", type=_triple, metavar="E,N,U", help="steady wind in m/s (default 2,1,0)")
    fl.add_argument("--gusts", type=float, help="gust strength, m/s 1-sigma (default 1.0)")
    fl.add_argument("--rtk-noise", type=_triple, metavar="SX,SY,SZ",
                    help="1-sigma noise in m on the positions given to reconstruction (default 0.02,0.02,0.03)")
    fl.add_argument("--clean", action="store_true", help="no wind, noise or lighting effects (idealised)")
    fl.add_argument("--seed", type=int, default=0, help="random seed of wind, noise and image effects")
    fl.add_argument("--debug-depth", action="store_true", help="also save GT depth (debugging only)")
    fl.add_argument("--overwrite", action="store_true", help="replace an existing RUN/flight/")
    fl.set_defaults(func=cmd_fly)

    def run_options(sp):
        sp.add_argument("--scene", required=True, help="built-in scene name (see `sgpg scene --list`) or a scene folder")
        sp.add_argument("--proxy", default="inter", choices=["box", "coarse", "inter"], help="proxy (default inter)")
        sp.add_argument("--planner", default="sgpg", choices=list(PLANNERS),
                    help=PLANNER_HELP)
        sp.add_argument("--gsd", type=float, default=0.02, help="ground sample distance, m/px (default 0.02)")
        sp.add_argument("--overlap", type=_overlap, default=(0.53, 0.53), help="F or FORWARD,SIDE (default 0.53)")
        sp.add_argument("--camera", default="p4rtk_sim", help="camera preset (default p4rtk_sim)")
        sp.add_argument("--seed", type=int, default=0, help="seed for scene, route, wind and noise (default 0)")
        sp.add_argument("--rerun", action="store_true", help="write RUN/run.rrd, a rerun recording of the whole run")
        sp.add_argument("--clean", action="store_true", help="fly without wind, noise or lighting effects")
        sp.add_argument("--compare", action="store_true", help="also solve the route with OR-Tools and report it")
        sp.add_argument("--dense-max-images", type=int, help="limit the dense reference images (quick looks)")

    r = sub.add_parser("run", parents=[common], help="scene -> plan -> fly -> reconstruct -> evaluate",
                       description="All stages in one run folder. Finished stages whose settings and inputs are "
                                   "unchanged are skipped; a failing stage keeps the earlier outputs.")
    run_options(r)
    r.add_argument("--out", required=True, type=Path, help="run folder")
    r.add_argument("--overwrite", action="store_true", help="redo every stage")
    r.set_defaults(func=cmd_run)

    rc = sub.add_parser("reconstruct", parents=[common], help="SfM + dense model from RUN/flight (pycolmap, CPU)",
                        description="Writes RUN/recon/: sparse/ (COLMAP model), dense.ply, summary.json, colmap.log.")
    rc.add_argument("--run", required=True, help="run folder")
    rc.add_argument("--dense-max-images", type=int, help="limit the dense reference images")
    rc.set_defaults(func=cmd_reconstruct)

    ev = sub.add_parser("evaluate", parents=[common], help="precision/recall/F-score against the GT",
                        description="Writes RUN/metrics.json, RUN/report.md and RUN/run.rrd and prints the table.")
    ev.add_argument("--run", required=True, help="run folder")
    ev.add_argument("--no-rerun", action="store_true", help="skip the rerun recording")
    ev.set_defaults(func=cmd_evaluate)

    sw = sub.add_parser("sweep", parents=[common], help="many runs over overlaps, proxies, planners, GSDs, scenes",
                        description="Comma-separated lists are swept as a Cartesian product, e.g. --overlap "
                                    "45,53,60,66-33 --planner sgpg,oblique. Writes SWEEP/sweep.csv, sweep.md, sweep_*.png.")
    sw.add_argument("--scene", default="mini", help="scene names or folders (default mini)")
    sw.add_argument("--proxy", help="proxies: box,coarse,inter (default inter)")
    sw.add_argument("--planner", help=f"planners: {','.join(PLANNERS)} (default sgpg)")
    sw.add_argument("--gsd", help="GSDs in m/px (default 0.02)")
    sw.add_argument("--overlap", help="overlaps: F or FORWARD-SIDE, percent or fractions (default 53)")
    sw.add_argument("--camera", default="p4rtk_sim", help="camera preset (default p4rtk_sim)")
    sw.add_argument("--seed", type=int, default=0, help="seed (default 0)")
    sw.add_argument("--workers", type=int, default=2, help="parallel worker processes (default 2)")
    sw.add_argument("--ray-address", help="run the runs as tasks on this Ray cluster instead")
    sw.add_argument("--until", default="evaluate", choices=["plan", "fly", "reconstruct", "evaluate"],
                    help="last stage of each run (default evaluate; plan: a planning-only table in seconds)")
    sw.add_argument("--rerun", action="store_true", help="write a rerun recording per run")
    sw.add_argument("--dense-max-images", type=int, help="limit dense reference images per run")
    sw.add_argument("--out", required=True, type=Path, help="sweep folder")
    sw.set_defaults(func=cmd_sweep)

    rg = sub.add_parser("regress", parents=[common], help="fail when plan or model quality drops against a baseline",
                        description="Compares RUN/metrics.json (or every run of a sweep) with a baseline JSON; exit 1 "
                                    "when a quality metric drops or a cost metric rises beyond its tolerance.")
    rg.add_argument("--baseline", required=True, help="baseline JSON (e.g. baselines/mini.json)")
    rg.add_argument("--run", required=True, help="run folder, metrics.json or sweep folder")
    rg.add_argument("--update", action="store_true", help="rewrite the baseline from the run")
    rg.set_defaults(func=cmd_regress)

    d = sub.add_parser("demo", parents=[common], help="run the main job on the built-in mini scene",
                       description="scene -> plan -> fly -> reconstruct -> evaluate on `mini` at 5 cm/px.")
    d.add_argument("--out", type=Path, default=Path("runs/demo"), help="run folder (default runs/demo)")
    d.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    d.set_defaults(func=cmd_demo)
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    level = logging.WARNING - 10 * min(args.verbose, 2)
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")
    try:
        return int(args.func(args) or 0)
    except SgpgError as exc:
        print(f"sgpg: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("sgpg: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
