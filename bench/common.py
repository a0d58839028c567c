"""Shared helpers for benchmark scripts: repeats, machine info, JSON output."""

from __future__ import annotations

import json
import os
import platform
import statistics
import sys
import time
from importlib import metadata
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]              # the repository
RESULTS = ROOT / "bench" / "results"


def yes(v) -> str:
    """A results-table verdict: yes, **no**, or - where a row has no target."""
    return "-" if v is None else ("yes" if v else "**no**")


def single(v) -> str:
    """The verdict of a rule that compares two configurations on single runs: given, but marked as deciding
    nothing (the run-to-run spread of F is 0.5-0.9 pt; the replicated comparisons decide)."""
    return "-" if v is None else f"{'yes' if v else 'no'} (single run: decides nothing)"


def machine() -> dict:
    versions = {}
    for pkg in ("numpy", "scipy", "trimesh", "open3d", "shapely", "pybullet", "pycolmap", "ortools"):
        try:
            versions[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            pass
    return {"python": sys.version.split()[0], "platform": platform.platform(), "cpus": os.cpu_count(),
            "processor": platform.processor(), "versions": versions}


def repeat(fn, n: int = 3) -> dict:
    """Run fn n times; min/median/max seconds and the last return value."""
    times, out = [], None
    for _ in range(n):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return {"min_s": min(times), "median_s": statistics.median(times), "max_s": max(times), "n": n}, out


def write(name: str, payload: dict) -> Path:
    RESULTS.mkdir(parents=True, exist_ok=True)
    path = RESULTS / f"{name}.json"
    payload = {"benchmark": name, "date": time.strftime("%Y-%m-%d"), "machine": machine(), **payload}
    path.write_text(json.dumps(payload, indent=1))
    print(json.dumps(payload, indent=1))
    return path


SPECS = ROOT / "bench" / "experiments" / "specs"


def spec_runs(spec_name: str, extra_vary: list[tuple[str, list[str]]] = ()):
    """(spec, runs) of an experiment spec (bench/experiments/specs/NAME.toml), as `sgpg sweep --spec` expands it."""
    from eval.experiments.sweep import expand_spec, read_spec

    spec = read_spec(SPECS / f"{spec_name}.toml")
    return spec, expand_spec(spec, extra_vary)


def run_spec(spec_name: str, root: Path, workers: int = 2, extra_vary=()) -> list[tuple[str, Path, dict]]:
    """Run an experiment spec with the sweep machinery into root (resumable like `sgpg sweep --spec`);
    (run name, run folder, sweep row) per run."""
    from eval.experiments.sweep import run_sweep

    spec, runs = spec_runs(spec_name, extra_vary)
    rows = run_sweep(Path(root), runs, workers=workers, until=spec.until, varied=tuple(p for p, _ in spec.vary))
    return [(name, Path(root) / name, r) for (name, _), r in zip(runs, rows)]


def spec_main(doc: str, spec_name, extra=None):
    """The command line of a benchmark that runs one spec (its name, or a function of the parsed arguments that
    gives it): --out (resumable; default a temporary folder), --workers, and what `extra(parser)` adds; (parsed
    args, runs as run_spec gives them)."""
    import argparse
    import tempfile

    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    ap.add_argument("--out", type=Path, default=None, help="keep the runs here (resumable; default: a temporary folder)")
    ap.add_argument("--workers", type=int, default=2)
    if extra is not None:
        extra(ap)
    args = ap.parse_args()
    name = spec_name(args) if callable(spec_name) else spec_name
    root = args.out or Path(tempfile.mkdtemp(prefix=f"bench_{name}_"))
    return args, run_spec(name, root, args.workers)


def run_row(root: Path, name: str, args: list[str]) -> dict:
    """`sgpg run` into root/name with args; a row of images, registered and P/R/F at 0.1 m (printed)."""
    from eval.cli import main as sgpg

    rc = sgpg(["-q", "run", "--out", str(root / name), *args])
    return collect_row(root, name, args, rc)


def collect_row(root: Path, name: str, args: list[str], rc: int | None = None) -> dict:
    """The row of a finished run root/name (its metrics.json; args are recorded as given)."""
    run = root / name
    m = json.loads((run / "metrics.json").read_text()) if (run / "metrics.json").is_file() else {}
    row = {"run": name, "rc": rc, "args": args, "n_images": m.get("n_images"), "n_registered": m.get("n_registered"),
           **{f"{k}_0.1": (m.get(k) or {}).get("0.1") for k in ("precision", "recall", "fscore")}}
    print(json.dumps(row), flush=True)
    return row


SCORES = ("status", "n_registered", "n_images", "fscore_0.1", "precision_0.1", "recall_0.1", "fscore_buildings_0.1")


def sweep_scores(name: str, r: dict, **extra) -> dict:
    """A benchmark row from a sweep row: the run's name, what it varied (extra), its outcome and scores at 0.1 m."""
    return {"run": name, **extra, **{k: r.get(k) for k in SCORES}}


def image_new_area(camera, gsd: float, overlap: float) -> float:
    """m^2 of new surface one image adds at this GSD and overlap (forward = side): the coverage bound's cell."""
    return camera.width * gsd * camera.height * gsd * (1 - overlap) ** 2


def polygon_line_ratio(result, cell: float) -> float:
    """A plan's polygon + line viewpoints against the coverage bound of its polygon primitives' area."""
    by = result.plan["diagnostics"]["n_by_primitive"]
    bound = sum(p.area for p in result.geometry.primitives.polygons) / cell
    return (by.get("polygon", 0) + by.get("line", 0)) / bound


def planner_config(planner: str, gsd: float, sets: list[str] = ()):
    """The planner's config of a default run with this planner and GSD and the `--set` values under
    plan.planner (e.g. "share.lam=0.3"), as `sgpg run --planner P --gsd G --set ...` would make it."""
    from eval.config import RunConfig
    from eval.overrides import apply_set
    from sgpg.options import set_path

    cfg = set_path(set_path(RunConfig(), "plan.planner.planner", planner), "plan.planner.geometry.gsd_m", gsd)
    for x in sets:
        cfg = apply_set(cfg, f"plan.planner.{x}")
    return cfg.plan.planner
