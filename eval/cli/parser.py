"""The argument parser of `sgpg`: one small builder per command; the stage options come from the
config tree (eval.cli.options)."""

from __future__ import annotations

import argparse
from pathlib import Path

from eval.cli import commands as c
from eval.cli.options import Parser, add_common_run_flags, add_section_flags
from sgpg.plan.planner import PlanConfig
from sgpg.planners.registry import NAMES as PLANNERS

DEFAULTS = PlanConfig()


def _common() -> argparse.ArgumentParser:
    # -v and -q also after the subcommand (SUPPRESS keeps a value given before it)
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("-v", "--verbose", action="count", default=argparse.SUPPRESS, help="more log output")
    common.add_argument("-q", "--quiet", action="store_true", default=argparse.SUPPRESS, help="no progress bars")
    return common


def _seed(p, what: str) -> None:
    p.add_argument("--seed", type=int, metavar="N", help=f"seed of {what} (the named seeds override it)")


def _scene(sub, common) -> None:
    s = sub.add_parser("scene", parents=[common], help="generate a built-in ground-truth scene or import a mesh",
                       description="Write a scene folder: textured GT mesh, proxies box/coarse/inter, scene.json.")
    s.add_argument("name", nargs="?", help="built-in scene name (see --list)")
    s.add_argument("--out", type=folder, help="folder that becomes the scene (created; must be empty)")
    s.add_argument("--list", action="store_true", help="list the built-in scenes and exit")
    s.add_argument("--from-mesh", metavar="FILE", help="import FILE (OBJ/PLY/GLB/STL) as the GT instead")
    s.add_argument("--overwrite", action="store_true", help="replace an existing non-empty --out folder")
    _seed(s, "the scene generator")
    add_section_flags(s, ("scene",), skip=("scene",))
    add_common_run_flags(s)
    s.set_defaults(func=c.cmd_scene)


def _plan(sub, common) -> None:
    pl = sub.add_parser("plan", parents=[common], help="plan a photographic mission on a scene's proxy",
                        description="SGP-G planning: SDSM, primitives, viewpoints, optimisation, route, mission "
                                    "files. Writes RUN/plan.json, RUN/mission/, RUN/plan.png, RUN/planning/.")
    pl.add_argument("--out", type=folder, help="run folder (pictures only with --stage primitives)")
    pl.add_argument("--overwrite", action="store_true", help="replace an existing plan (and RUN/scene) in --out")
    pl.add_argument("--stage", default="all", choices=["all", "primitives"],
                    help="'primitives' stops after viewpoint placement and only writes pictures")
    _seed(pl, "the route search")
    add_section_flags(pl, ("scene", "plan"))
    add_common_run_flags(pl)
    pl.set_defaults(func=c.cmd_plan)


def _single(sub, common, name: str, section: str, help: str, description: str, func, seed: str | None = None) -> None:
    p = sub.add_parser(name, parents=[common], help=help, description=description)
    p.add_argument("--run", required=True, type=folder, help="run folder")
    p.add_argument("--overwrite", action="store_true", help=f"redo the {name} stage even if it is up to date, "
                                                            f"replacing its outputs")
    if seed:
        _seed(p, seed)
    add_section_flags(p, (section,))
    add_common_run_flags(p)
    p.set_defaults(func=func)
    return p


def _run(sub, common) -> None:
    r = sub.add_parser("run", parents=[common], help="scene -> plan -> fly -> reconstruct -> evaluate",
                       description="All stages in one run folder. Stages whose settings, inputs and outputs are "
                                   "unchanged are skipped; a failing stage keeps the earlier outputs.")
    r.add_argument("--out", required=True, type=folder, help="run folder")
    r.add_argument("--overwrite", action="store_true", help="redo every stage")
    r.add_argument("--until", default="evaluate", choices=c.stage_choices(), help="last stage to run")
    r.add_argument("--explain", action="store_true", help="say which stages would run and why, and run nothing")
    _seed(r, "the scene, the route, the wind and the noise")
    add_section_flags(r, c.ALL_SECTIONS)
    add_common_run_flags(r)
    r.set_defaults(func=c.cmd_run)
    d = sub.add_parser("demo", parents=[common], help="run the main job on the built-in mini scene",
                       description="scene -> plan -> fly -> reconstruct -> evaluate on `mini` at 5 cm/px, with a "
                                   "rerun recording.")
    d.add_argument("--out", type=folder, default=Path("runs/demo"), help="run folder (default runs/demo)")
    d.add_argument("--overwrite", action="store_true", help="redo every stage")
    _seed(d, "the scene, the route, the wind and the noise")
    add_section_flags(d, c.ALL_SECTIONS, skip=("scene",))
    add_common_run_flags(d)
    d.set_defaults(func=c.cmd_demo)


def _sweep(sub, common) -> None:
    sw = sub.add_parser("sweep", parents=[common], help="many runs over overlaps, proxies, planners, GSDs, scenes",
                        description="Comma-separated lists are swept as a Cartesian product, e.g. --overlap "
                                    "45,53,60,66-33 --planner sgpg,oblique. Writes SWEEP/sweep.csv, sweep.md, sweep_*.png.")
    sw.add_argument("--spec", type=Path, help="an experiment spec (TOML: [sweep] axes, [vary], [set], until), e.g. "
                    "bench/experiments/specs/overlap_zhlp_2cm.toml")
    sw.add_argument("--scene", help="scene names or folders (default mini)")
    sw.add_argument("--proxy", help="proxies: box,coarse,inter (default inter)")
    sw.add_argument("--planner", help=f"planners: {','.join(PLANNERS)} (default {DEFAULTS.planner})")
    sw.add_argument("--gsd", help=f"GSDs in m/px (default {DEFAULTS.geometry.gsd_m:g})")
    sw.add_argument("--overlap", help="overlaps: F or FORWARD-SIDE, percent or fractions (default 53)")
    sw.add_argument("--vary", action="append", metavar="PATH=V1,V2,...",
                    help="sweep any config field (paths as for --set; V1;V2 for values with commas); repeatable: the "
                         "product")
    sw.add_argument("--zip", metavar="AXIS,AXIS", help="take these swept axes together, value by value, instead of "
                    "their product, e.g. --planner sgpg-share,oblique --gsd 0.03,0.02 --zip planner,gsd")
    sw.add_argument("--replicates", type=int, metavar="N", help="run every configuration over N scene and flight seeds "
                    "(0..N-1, the same for all, so that they pair) and write replicates.md/.csv/.json: means, 95%% "
                    "intervals and paired differences")
    sw.add_argument("--first-seed", type=int, default=0, metavar="K", help="the replicates' first seed (default 0; "
                    "judge on seeds a default was not tuned on)")
    sw.add_argument("--workers", type=int, default=2, help="parallel worker processes (default 2)")
    sw.add_argument("--ray-address", help="run the runs as tasks on this Ray cluster instead")
    sw.add_argument("--until", default="evaluate", choices=c.stage_choices(),
                    help="last stage of each run (default evaluate; plan: a planning-only table in seconds)")
    sw.add_argument("--out", required=True, type=folder, help="sweep folder")
    _seed(sw, "the scene, the route, the wind and the noise")
    add_section_flags(sw, c.ALL_SECTIONS, skip=("scene", "proxy", "planner", "gsd", "overlap"))
    add_common_run_flags(sw)
    sw.set_defaults(func=c.cmd_sweep)


def _tools(sub, common) -> None:
    rg = sub.add_parser("regress", parents=[common], help="fail when plan or model quality drops against a baseline",
                        description="Compares RUN/metrics.json (or every run of a sweep) with a baseline JSON; exit 1 "
                                    "when a quality metric drops or a cost metric rises beyond its tolerance.")
    rg.add_argument("--baseline", required=True, help="baseline JSON (e.g. baselines/mini.json)")
    rg.add_argument("--run", required=True, type=folder, help="run folder, metrics.json or sweep folder")
    rg.add_argument("--update", action="store_true", help="rewrite the baseline from the run")
    rg.set_defaults(func=c.cmd_regress)
    pa = sub.add_parser("pareto", parents=[common], help="the Pareto fronts of several sweeps together",
                        description="Reads SWEEP/sweep.csv of every --sweep and writes OUT/pareto.md, pareto.csv and "
                                    "sweep_pareto.png: each planner's F-score against images and energy.")
    pa.add_argument("--sweep", required=True, action="append", type=Path, help="sweep folder (repeatable)")
    pa.add_argument("--out", required=True, type=folder, help="folder for the fronts")
    pa.set_defaults(func=c.cmd_pareto)
    ck = sub.add_parser("check", parents=[common], help="check the plan's 3D clearance (exit 1 on a violation)",
                        description="Every viewpoint and every leg of RUN/plan.json, sampled every 0.5 m, must keep "
                                    "the margin to the proxy the plan was made on (or to the GT with --against gt, or to "
                                    "the whole source file with --against FILE).")
    ck.add_argument("--run", required=True, type=folder, help="run folder with plan.json and scene/")
    ck.add_argument("--against", default="proxy", metavar="proxy|gt|FILE",
                    help="the mesh to measure against: the plan's proxy, the scene's GT, or the whole source file an "
                         "imported scene was cut from (a CityJSON or mesh file, read in the scene's frame)")
    ck.add_argument("--margin", type=float, help="the margin, m (default: the plan's own)")
    ck.set_defaults(func=c.cmd_check)
    ov = sub.add_parser("overlap", parents=[common], help="optimal forward/side overlap of a camera (Eq. 4)",
                        description="Solve the paper's 9-view overlap model for a camera; prints the overlap "
                                    "as fractions and the min/mean H over the central region.")
    ov.add_argument("--camera", default="p4rtk", help="camera preset (default p4rtk)")
    ov.add_argument("--width", type=int, help="image width in pixels (custom camera)")
    ov.add_argument("--height", type=int, help="image height in pixels (custom camera)")
    ov.add_argument("--focal-mm", type=float, help="focal length in mm (custom camera)")
    ov.add_argument("--pixel-um", type=float, help="pixel size in micrometres (custom camera)")
    ov.set_defaults(func=c.cmd_overlap)


def _version() -> str:
    from importlib import metadata

    try:
        return metadata.version("sgpg")
    except metadata.PackageNotFoundError:      # run from a checkout that is not installed
        return "unknown (not installed)"


def folder(text: str) -> Path:
    """A folder argument: never empty (Path("") would be the current folder)."""
    if not text.strip():
        raise argparse.ArgumentTypeError("an empty path is not a folder (give one, e.g. runs/mini)")
    return Path(text)


def build_parser() -> argparse.ArgumentParser:
    p = Parser(prog="sgpg", description="Geometric primitive-guided UAV photography planning (SGP-G) with flight "
                                        "simulation and reconstruction evaluation.")
    p.add_argument("-v", "--verbose", action="count", default=0, help="more log output (-v info, -vv debug)")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bars")
    p.add_argument("--version", action="version", version=f"sgpg {_version()}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=Parser)
    common = _common()
    _scene(sub, common)
    _plan(sub, common)
    fly = _single(sub, common, "fly", "flight", "fly RUN/plan.json in the simulator and take the pictures",
                  "pybullet quadrotor with a stabilised gimbal flies the plan in RUN/scene and writes RUN/flight/ "
                  "(images, captures.json, telemetry.csv, summary.json); with --mission FILE it flies that written "
                  "mission file as its client would (waits, speeds, turns, gimbal, photo triggers) into "
                  "RUN/mission_flights/NAME/.", c.cmd_fly, seed="wind, noise and image effects")
    fly.add_argument("--mission", metavar="FILE", help="fly this mission file of RUN/mission (.plan, .kmz, .csv) "
                                                       "instead of the plan")
    fly.add_argument("--mission-out", metavar="DIR", type=Path, help="folder for the --mission flight (default "
                                                                     "RUN/mission_flights/NAME)")
    _single(sub, common, "reconstruct", "reconstruct", "SfM + dense model from RUN/flight (pycolmap, CPU)",
            "Writes RUN/recon/: sparse/ (COLMAP model), dense.ply, summary.json, colmap.log.", c.cmd_reconstruct)
    _single(sub, common, "evaluate", "evaluate", "precision/recall/F-score against the GT",
            "Writes RUN/metrics.json, RUN/report.md, RUN/report.png (and RUN/run.rrd with --rerun).", c.cmd_evaluate)
    _run(sub, common)
    _sweep(sub, common)
    _tools(sub, common)
    return p
