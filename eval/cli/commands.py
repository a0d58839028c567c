"""The commands: each parses nothing itself (the parser is built in eval.cli.parser), turns its
arguments into a RunConfig and runs stages of the one registry (eval.pipeline.runner), then prints a
short summary. Every failure is an exception that eval.cli.main turns into one line."""

from __future__ import annotations

from pathlib import Path

from eval.cli.logs import RUN_LOG
from eval.cli.options import config_from_args, describe
from eval.cli.progress import Bars, StageBar
from eval.config import RunConfig
from eval.pipeline.runner import Runner, get_stage, stage_names
from sgpg.contract.paths import RunPaths
from sgpg.contract.status import Outcome
from sgpg.contract.summaries import FlightSummary, ReconSummary
from sgpg.errors import InputError
from sgpg.options import set_path

STAGE_SECTIONS = {"scene": ("scene",), "plan": ("scene", "plan"), "fly": ("flight",),
                  "reconstruct": ("reconstruct",), "evaluate": ("evaluate",)}
ALL_SECTIONS = ("scene", "plan", "flight", "reconstruct", "evaluate")


def _config(args, base: RunConfig, sections) -> RunConfig | None:
    cfg = config_from_args(args, base, sections)
    if getattr(args, "print_config", False):
        print(describe(cfg))
        return None
    return cfg


def run_stages(root: Path, cfg: RunConfig, names: list[str], overwrite: bool, quiet: bool) -> Runner:
    """Run single stages protectively: skip what is up to date, refuse to replace other outputs
    unless `overwrite`; the folder is locked only when a stage runs."""
    with Runner(root, cfg, Bars(not quiet), on_lock=RUN_LOG.attach) as runner:
        for name in names:
            stage = get_stage(name)
            if not overwrite and runner.up_to_date(stage):
                print(f"{name}: up to date (pass --overwrite to redo it)")
                continue
            runner.lock()
            if not overwrite and runner.up_to_date(stage):
                print(f"{name}: up to date (another sgpg has just made it)")
                continue
            stale = runner.stale_outputs(stage)
            if stale and not overwrite and not stage.in_place(runner.paths, cfg):
                why = "; ".join(runner.why_stale(stage)[:3])
                raise InputError(f"{stale[0]} exists but is not the recorded result of these settings and inputs "
                                 f"({why}); pass --overwrite to replace it")
            runner.execute(stage, force=True)
    return runner


# -- scene -------------------------------------------------------------------------------------
def cmd_scene(args) -> int:
    from scenes.catalog import DESCRIPTIONS

    if args.list:
        for name, text in DESCRIPTIONS.items():
            print(f"{name:8s} {text}")
        return 0
    if args.out is None:
        raise InputError("--out DIR is required (the folder that becomes the scene)")
    source = args.from_mesh or args.name
    if not source:
        raise InputError("give a scene NAME (see --list) or --from-mesh FILE")
    base = set_path(RunConfig(), "scene.source", str(source))
    cfg = _config(args, base, ("scene",))
    if cfg is None:
        return 0
    from scenes.config import build_scene

    bar = StageBar("scene", not args.quiet)
    try:
        result = build_scene(cfg.scene, Path(args.out), overwrite=args.overwrite, progress=bar)
    finally:
        bar.close()
    print(f"scene {Path(args.out).name} -> {result.path}: {result.n_gt_faces} GT faces, {len(result.texture_px)} "
          f"textures, proxies " + ", ".join(f"{k} {v}" for k, v in result.proxy_faces.items()) + " faces, "
          f"{sum(result.seconds.values()):.1f} s")
    from scenes.deficit import describe

    if result.deficits:
        print("proxy deficit against the GT: " + "; ".join(describe(k, d) for k, d in result.deficits.items()))
    return 0


# -- plan --------------------------------------------------------------------------------------
def _require_scene(args) -> None:
    if not hasattr(args, "scene__source"):
        raise InputError("--scene is required: a built-in scene name, a scene folder or a mesh file")


def cmd_plan(args) -> int:
    _require_scene(args)
    cfg = _config(args, RunConfig(), ("plan",))
    if cfg is None:
        return 0
    if args.stage == "primitives":
        return _primitives(args, cfg)
    if args.out is None:
        raise InputError("--out RUN is required (the run folder for plan.json and mission/)")
    run_stages(Path(args.out), cfg, ["scene", "plan"], args.overwrite, args.quiet)
    from sgpg.contract.records import PlanRecord, read_plan_timings

    paths = RunPaths(args.out)
    m = PlanRecord.from_json(paths.plan_json).metrics
    seconds = read_plan_timings(paths).get("planning_time_s")
    print(f"plan -> {paths.plan_json}: {m['n_viewpoints']} viewpoints, {m['path_length_m']:.0f} m, "
          f"{m['flight_time_s']:.0f} s, {m['energy_j'] / 1000:.1f} kJ, reconstructable "
          f"{100 * m['reconstructable_fraction']:.1f}%" + (f", planned in {seconds:.1f} s" if seconds is not None else ""))
    _print_returns(paths)
    return 0


def _print_returns(paths: RunPaths) -> None:
    """Each sortie's return altitude, and where each client takes it."""
    import json

    index_file = paths.mission / "index.json"
    if not index_file.is_file():
        return
    by: dict[int, dict[str, float]] = {}
    for f in json.loads(index_file.read_text()).get("files", []):
        if "return_altitude_m" in f:
            client = f["client"].split("-")[1] if f["client"].startswith("qgc") else f["client"].split("-")[0]
            got = by.setdefault(f["sortie"], {})
            got[client] = max(got.get(client, 0.0), f["return_altitude_m"])
    for sortie, alt in sorted(by.items()):
        print(f"sortie {sortie}: return altitude above take-off PX4 {alt.get('px4', 0):g} m, ArduPilot "
              f"{alt.get('ardupilot', 0):g} m (load mission/qgc_*_s{sortie:02d}*.params), DJI {alt.get('dji', 0):g} m "
              f"(in the KMZ), Litchi: set {alt.get('litchi', 0):g} m in the app")


def _primitives(args, cfg: RunConfig) -> int:
    """`plan --stage primitives`: the geometry only, as counts, a PNG and (with --plan-recording) a recording."""
    from scenes.config import scene_kind
    from sgpg.geometry.camera import get_camera
    from sgpg.plan.geometry_arrays import PlanPicture
    from sgpg.plan.viz import overview_png, save_plan_recording
    from sgpg.primitives.candidates import run_geometry
    from sgpg.site.build import load_scene_proxy

    if scene_kind(cfg.scene.source) != "folder":
        raise InputError("--stage primitives needs --scene DIR, a scene folder")
    pc = cfg.plan.planner
    mesh, ground_z = load_scene_proxy(Path(cfg.scene.source), pc.proxy)
    bar = StageBar("geometry", not args.quiet)
    try:
        geo = run_geometry(mesh, get_camera(pc.camera), pc.geometry, ground_z, progress=bar)
    finally:
        bar.close()
    print("geometry: " + ", ".join(f"{k} {v}" for k, v in geo.counts().items()))
    print("seconds: " + ", ".join(f"{k[:-2]} {v:.3f}" for k, v in geo.seconds.items()))
    if args.out:
        out = RunPaths(args.out)
        out.root.mkdir(parents=True, exist_ok=True)
        pic = PlanPicture.from_geometry(geo)
        overview_png(out.root / "primitives.png", pic)
        print(f"overview -> {out.root / 'primitives.png'}")
        if cfg.plan.recording:
            save_plan_recording(out.plan_rrd, pic)
            print(f"rerun recording -> {out.plan_rrd}")
    return 0


# -- fly, reconstruct, evaluate ------------------------------------------------------------------
def _single(args, name: str) -> tuple[Runner, RunPaths] | None:
    cfg = _config(args, RunConfig(), STAGE_SECTIONS[name])
    if cfg is None:
        return None
    if not Path(args.run).is_dir():
        raise InputError(f"run folder {args.run} does not exist" if not Path(args.run).exists()
                         else f"{args.run} is a file, not a run folder")
    return run_stages(Path(args.run), cfg, [name], args.overwrite, args.quiet), RunPaths(args.run)


def cmd_fly(args) -> int:
    if getattr(args, "mission", None):
        return _fly_file(args)
    done = _single(args, "fly")
    if done is None:
        return 0
    s = FlightSummary.read(done[1].flight_summary)
    print(f"flight {s.status}: {s.captures}/{s.planned} captures, {s.flight_time_s:.0f} s, "
          f"{s.energy_j / 1000:.1f} kJ, tracking error at the shutter mean {100 * s.mean_tracking_error_m:.1f} cm "
          f"max {100 * s.max_tracking_error_m:.1f} cm, real-time x{s.real_time_factor:.0f}, "
          f"render {s.render_fps:.1f} fps")
    return 0


def _fly_file(args) -> int:
    """`sgpg fly --mission FILE`: fly a written mission file with its client's semantics, not the plan."""
    from sim.file_flight import fly_run_file

    cfg = _config(args, RunConfig(), STAGE_SECTIONS["fly"])
    if cfg is None:
        return 0
    if not Path(args.run).is_dir():
        raise InputError(f"run folder {args.run} does not exist")
    progress = StageBar("fly " + Path(args.mission).name, not getattr(args, "quiet", False))
    try:
        s, out = fly_run_file(Path(args.run), Path(args.mission), args.mission_out, cfg.flight, progress)
    finally:
        progress.close()
    e = s["errors"]
    line = (f"{s['file']} ({s['client']}) {s['status']}: {s['photos']}/{s['photos_in_file']} photos, "
            f"{s['flight_time_s']:.0f} s, {s['energy_j'] / 1000:.1f} kJ")
    if "energy_ratio_to_sized" in s:
        line += (f" ({100 * s['energy_ratio_to_sized']:.0f}% of the sortie's sizing, {100 * s['left_share']:.0f}% of "
                 f"the battery left, reserve {100 * s['reserve']:.0f}%)")
    if e["position_m"]["max"] is not None:
        line += (f"; photo position error p95 {100 * e['position_m']['p95']:.1f} cm, heading p95 "
                 f"{e['yaw_deg']['p95']:.2f} deg, pitch p95 {e['pitch_deg']['p95']:.2f} deg")
    print(line + f" -> {out}")
    ok = s["status"] == "ok" and s.get("above_reserve", True) and s["photos"] == s["photos_in_file"]
    return 0 if ok else 1


def cmd_reconstruct(args) -> int:
    done = _single(args, "reconstruct")
    if done is None:
        return 0
    s = ReconSummary.read(done[1].recon_summary)
    sfm = s.sfm
    print(f"reconstruction {s.status}: {sfm['n_registered']}/{sfm['n_images']} registered, {sfm.get('n_points', 0)} "
          f"points, reprojection {sfm.get('reprojection_error_px') or float('nan'):.3f} px, dense "
          f"{(s.dense or {}).get('n_points', 0)} points, {s.seconds or 0:.0f} s (COLMAP log: "
          f"{done[1].rel(done[1].colmap_log)})")
    return 0 if s.outcome is Outcome.OK else 1


def cmd_evaluate(args) -> int:
    done = _single(args, "evaluate")
    if done is None:
        return 0
    from eval.pipeline.harness import metrics

    m = metrics(done[1].root)
    print_metrics(m)
    return 0 if Outcome.of(m.get("status")).ok else 1


def print_metrics(m: dict) -> None:
    print(f"status: {m.get('status')}; images {m.get('n_registered')}/{m.get('n_images')} registered")
    if m.get("precision"):
        print("threshold  precision  recall  F-score")
        for d in m["precision"]:
            print(f"{d:>8s} m  {100 * m['precision'][d]:8.1f}%  {100 * m['recall'][d]:5.1f}%  {100 * m['fscore'][d]:6.1f}%")
        if m.get("precision_90_m") is not None:
            print(f"90% distances: precision {m['precision_90_m']:.3f} m, recall {m['recall_90_m']:.3f} m")


# -- run, demo -----------------------------------------------------------------------------------
def _run(args, base: RunConfig) -> int:
    from eval.pipeline.harness import metrics, run_all

    cfg = _config(args, base, ALL_SECTIONS)
    if cfg is None:
        return 0
    if getattr(args, "explain", False):
        return _explain(Path(args.out), cfg, args.until, args.overwrite)
    runner = run_all(Path(args.out), cfg, until=args.until, force=args.overwrite, progress=Bars(not args.quiet),
                     on_lock=RUN_LOG.attach)
    if runner.skipped:
        print(f"skipped (up to date): {', '.join(runner.skipped)}")
    print("stage seconds: " + ", ".join(f"{k} {v:.0f}" for k, v in runner.timings.items()))
    paths = RunPaths(args.out)
    if args.until != "evaluate":
        print(f"stopped after {args.until} -> {paths.root}")
        return 0
    m = metrics(paths.root)
    print_metrics(m)
    print(f"report -> {paths.report_md}" + (f", recording -> {paths.recording}" if cfg.evaluate.recording else ""))
    return 0 if Outcome.of(m.get("status")).ok else 1


def _explain(root: Path, cfg: RunConfig, until: str, overwrite: bool) -> int:
    """`sgpg run --explain`: each stage up to `until`, up to date or why it would run; nothing is run or written."""
    names = list(stage_names())
    runner = Runner(root, cfg)
    earlier = None
    for name in names[: names.index(until) + 1]:
        why = ["--overwrite redoes every stage"] if overwrite else runner.why_stale(get_stage(name))
        if not why and earlier:
            why = [f"it follows {earlier}, which runs (its inputs may change)"]
        print(f"{name}: " + ("up to date" if not why else "would run: " + "; ".join(why)))
        earlier = earlier or (name if why else None)
    return 0


def cmd_run(args) -> int:
    _require_scene(args)
    return _run(args, RunConfig())


DEMO = (("scene.source", "mini"), ("plan.planner.geometry.gsd_m", 0.05), ("evaluate.recording", True))


def cmd_demo(args) -> int:
    """The main job on the built-in `mini` scene: scene -> plan -> fly -> reconstruct -> evaluate."""
    base = RunConfig()
    for path, value in DEMO:
        base = set_path(base, path, value)
    args.until = "evaluate"
    return _run(args, base)


# -- sweep, regress, overlap -----------------------------------------------------------------------
def _with_spec(args) -> None:
    """Fill the sweep's axes, --vary, --set and --until from --spec; an axis given both ways is refused."""
    from eval.experiments.sweep import SWEPT, read_spec

    spec = read_spec(args.spec)
    both = [k for k in SWEPT if k in spec.axes and getattr(args, k) is not None]
    if both:
        raise InputError(f"--{both[0]} is given by the spec {args.spec} too; give it once")
    for k, text in spec.axes.items():
        setattr(args, k, text)
    args.vary = [f"{p}=" + ";".join(v) for p, v in spec.vary] + list(args.vary or [])
    args.set = list(spec.sets) + list(args.set or [])
    if args.until == "evaluate":
        args.until = spec.until
    if not args.replicates:
        args.replicates, args.first_seed = spec.replicates, spec.first_seed
    if spec.zipped and args.zip is None:
        args.zip = ",".join(spec.zipped)
    print(f"experiment {spec.name}: {spec.description}".rstrip(": "))


def cmd_sweep(args) -> int:
    from eval.experiments.sweep import expand, parse_list, parse_vary, run_sweep

    if args.spec is not None:
        _with_spec(args)
    args.scene = args.scene or "mini"
    lists = {k: parse_list(getattr(args, k), k) for k in ("scene", "proxy", "planner", "gsd", "overlap")}
    base = set_path(RunConfig(), "scene.source", lists["scene"][0] if lists["scene"] else "mini")
    cfg = _config(args, base, ALL_SECTIONS)
    if cfg is None:
        return 0
    varies = [parse_vary(v, cfg) for v in args.vary or []]
    if len({p for p, _ in varies}) != len(varies):
        raise InputError("--vary: a path is given twice; list all its values in one --vary")
    runs = expand(cfg, lists, varies, tuple(k.strip() for k in (args.zip or "").split(",") if k.strip()))
    if args.replicates:
        from eval.experiments.replicates import replicate

        runs = replicate(runs, args.replicates, args.first_seed)
    print(f"sweep of {len(runs)} runs -> {args.out}")
    bar = StageBar("sweep", not args.quiet)
    try:
        rows = run_sweep(Path(args.out), runs, workers=args.workers, ray_address=args.ray_address, progress=bar,
                         until=args.until, varied=tuple(p for p, _ in varies))
    finally:
        bar.close()
    print((Path(args.out) / "sweep.md").read_text())
    if (Path(args.out) / "replicates.md").is_file():
        print((Path(args.out) / "replicates.md").read_text())
    return 0 if all(Outcome.of(r["status"]).ok for r in rows) else 1


def cmd_pareto(args) -> int:
    from eval.experiments import pareto

    rows = pareto.read_sweeps(args.sweep)
    Path(args.out).mkdir(parents=True, exist_ok=True)
    if not pareto.write(Path(args.out), rows):
        raise InputError("no run of these sweeps has both a cost and a quality")
    print((Path(args.out) / "pareto.md").read_text())
    return 0


def cmd_regress(args) -> int:
    from eval.experiments.regress import regress

    ok, text = regress(Path(args.baseline), Path(args.run), update=args.update)
    print(text)
    return 0 if ok else 1


def cmd_overlap(args) -> int:
    import numpy as np

    from sgpg.geometry.camera import Camera, get_camera
    from sgpg.reconstructability.overlap import (
        line_reconstructable_range,
        optimal_overlap,
    )

    custom = [args.width, args.height, args.focal_mm, args.pixel_um]
    if any(v is not None for v in custom):
        if not all(v is not None for v in custom):
            raise InputError("give all of --width --height --focal-mm --pixel-um, or --camera PRESET")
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


CHECK_PAD_M = 50.0            # --against FILE: surfaces this far beyond the flight's extent (and the margin) are read


def cmd_check(args) -> int:
    """The plan's 3D clearance to its proxy (or to the GT, or the source file): exit 1 when the margin is broken."""
    import numpy as np

    from sgpg.contract.records import PlanRecord, SceneRecord
    from sgpg.geometry.raycast import Raycaster
    from sgpg.route.clearance import check_flight
    from sgpg.route.flightpath import FlightPath
    from sgpg.site.proxy import load_proxy, read_mesh

    paths = RunPaths(args.run)
    plan = PlanRecord.from_json(paths.plan_json)
    scene = SceneRecord.from_folder(paths.scene)
    margin = args.margin if args.margin is not None else float(plan.config.get("sdsm", {}).get("margin_m", 2.0))
    flight = FlightPath.from_plan(plan)
    if args.against == "gt":
        mesh = read_mesh(scene.gt_path(paths.scene))           # geometry only: textures cost gigabytes
    elif args.against == "proxy":
        mesh = load_proxy(scene.proxy_path(paths.scene, plan.proxy))
    else:
        from scenes.recheck import source_near

        reach = np.array([flight.points[:, :2].min(axis=0), flight.points[:, :2].max(axis=0)])
        mesh = source_near(Path(args.against), scene, reach, margin + CHECK_PAD_M)
    rc = Raycaster(mesh)
    c = check_flight(rc, flight, [v.id for v in plan.viewpoints], margin)
    print(f"{args.against}: plan " + c.summary())
    ok = c.ok
    if scene.area is not None:
        ok &= _check_imported(flight, scene.area, margin)
    if (paths.mission / "index.json").is_file():
        ok &= _check_files(paths, plan, scene, rc, margin, args.against)
    return 0 if ok else 1


def _check_imported(flight, area, margin: float) -> bool:
    """Whether the flight stays inside the area a --bbox cut imported every obstacle of."""
    from sgpg.site.area import containment

    c = containment(flight.points, area.imported)
    x, y = flight.points[c.worst, :2]
    print(f"imported area (--bbox grown by {area.reach_m:g} m): the flight stays at least {c.inside_m:.2f} m inside "
          f"it" + ("" if c.ok(margin) else f"; at ({x:.1f}, {y:.1f}) that is inside the {margin:g} m margin"))
    return c.ok(margin)


def _check_files(paths: RunPaths, plan, scene, rc, margin: float, against: str) -> bool:
    """Every mission file as its client flies it, and the way home from every point of it at the return altitude
    it sets, with its lost-link action."""
    from sgpg.mission import mission_checks

    checks = mission_checks(paths.mission, plan, scene, rc)
    ok = True
    for c in checks:
        bad = c["clearance_m"] < margin - 0.05
        ok &= not bad
        print(f"{against}: {c['file']}: closest {c['clearance_m']:.2f} m"
              + (f" at {c['at']}, inside the {margin:g} m margin" if bad else ""))
    for c in (c for c in checks if "return" in c):
        r, problems = c["return"], []
        if r["altitude_m"] is None:
            problems.append("it sets no return altitude")
        elif r["clearance_m"] < margin - 0.05:
            problems.append(f"the way home passes {r['clearance_m']:.2f} m from the {against} at {r['at']}")
        if r["lost_link_problem"]:
            problems.append(f"lost link does not return: {r['lost_link_problem']}")
        ok &= not problems
        where = f" (set it in {r['set_in_app']})" if r["set_in_app"] else ""
        alt = "-" if r["altitude_m"] is None else f"{r['altitude_m']:g} m"
        print(f"{against}: {c['file']}: return at {alt}{where}, closest on the way home "
              f"{r['clearance_m']:.2f} m" + ("; " + "; ".join(problems) if problems else ""))
    return ok


def stage_choices() -> list[str]:
    return list(stage_names())
