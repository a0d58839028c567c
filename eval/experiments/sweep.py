"""`sgpg sweep`: many runs over overlap ratios, proxies, planners, GSDs and scenes, with a table and plots.

Grammar: each swept option takes a comma-separated list; an overlap item is F (both) or
FORWARD-SIDE, in percent or fractions: `--overlap 45,53,56,60,66,66-33,66-8 --planner sgpg,oblique`.
`--vary PATH=V1,V2,...` sweeps any field of the config tree (the paths of `--set` and `--print-config`),
each value parsed and checked by that field's own parser; values that hold commas themselves (a wind
vector) are separated by `;`. Several `--vary` and the options above give their product.
The runs are the Cartesian product, each in SWEEP/<name>/ (resumable like `sgpg run`). They run in
worker processes by default (`--workers`), or as tasks on a Ray cluster with `--ray-address`
(imported only then). Writes SWEEP/sweep.csv, SWEEP/sweep.md (the paper's table style) and one PNG
plot per metric against each swept variable, and each planner's Pareto front of quality against images
and energy (eval.experiments.pareto: SWEEP/pareto.md, pareto.csv, sweep_pareto.png).
"""

from __future__ import annotations

import csv
import itertools
import logging
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path

from eval.config import RunConfig
from eval.experiments import pareto, replicates
from eval.experiments.replicates import replicate
from eval.overrides import apply_set
from eval.pipeline import lock
from eval.pipeline.harness import metrics, run_all
from sgpg.constants import PROXIES
from sgpg.contract.paths import RunPaths
from sgpg.contract.records import PlanRecord, read_plan_timings
from sgpg.contract.status import Outcome, stopped_after
from sgpg.contract.summaries import FlightSummary
from sgpg.errors import InputError
from sgpg.options import get_path, set_path
from sgpg.parsing import parse_overlap
from sgpg.planners.registry import NAMES as PLANNERS

log = logging.getLogger(__name__)

SWEPT = ("scene", "proxy", "planner", "gsd", "overlap")
PATHS = {"scene": "scene.source", "proxy": "plan.planner.proxy", "planner": "plan.planner.planner",
         "gsd": "plan.planner.geometry.gsd_m"}
COLUMNS = ["name", "scene", "proxy", "planner", "gsd_m", "forward", "side", "status", "n_images", "n_registered",
           "reconstructable", "predicted", "precision_0.1", "precision_90_m", "recall_0.1", "recall_90_m", "fscore_0.1",
           "fscore_buildings_0.1", "length_m", "time_s", "energy_j", "planning_s", "flown_time_s", "energy_flown_j"]


def parse_list(text: str | None, kind: str) -> list:
    if text is None:
        return []
    items = [t.strip() for t in text.split(",") if t.strip()]
    if not items:
        raise InputError(f"--{kind} has no values")
    if kind == "overlap":
        return [parse_overlap(t) for t in items]
    if kind == "gsd":
        try:
            vals = [float(t) for t in items]
        except ValueError:
            raise InputError(f"--gsd values must be numbers, got {text!r}") from None
        if any(not v > 0 for v in vals):
            raise InputError("--gsd values must be > 0")
        return vals
    if kind == "proxy" and not set(items) <= set(PROXIES):
        raise InputError(f"--proxy values must be among {', '.join(PROXIES)}, got {text!r}")
    if kind == "planner" and not set(items) <= set(PLANNERS):
        raise InputError(f"--planner values must be among {', '.join(PLANNERS)}, got {text!r}")
    return items


def parse_vary(text: str, base: RunConfig) -> tuple[str, list[str]]:
    """`PATH=V1,V2,...` (or `PATH=V1;V2` for values with commas) -> (path, value texts), each value checked
    by the field's own parser on `base` (one line naming the path and the value when it is refused)."""
    path, eq, values = text.partition("=")
    path = path.strip()
    if not eq or not path:
        raise InputError(f"--vary expects PATH=V1,V2,..., got {text!r}")
    items = [v.strip() for v in values.split(";" if ";" in values else ",") if v.strip()]
    if not items:
        raise InputError(f"--vary {path}: no values")
    if len(set(items)) != len(items):
        raise InputError(f"--vary {path}: a value is given twice ({values})")
    for v in items:
        apply_set(base, f"{path}={v}")
    return path, items


@dataclass(frozen=True)
class Spec:
    """An experiment as data (a TOML file): the axes of a sweep, its --vary paths, its fixed --set values and
    the stage it stops after. `sgpg sweep --spec FILE` runs it; bench/experiments/specs/ holds the project's."""

    name: str
    description: str
    axes: dict[str, str]                      # scene, proxy, planner, gsd, overlap -> comma-separated text
    vary: tuple[tuple[str, tuple[str, ...]], ...]
    sets: tuple[str, ...]                     # PATH=VALUE
    until: str = "evaluate"
    replicates: int = 0                       # each run over this many scene and flight seeds (0: once)
    first_seed: int = 0                       # ... from this seed on
    zipped: tuple[str, ...] = ()              # axes expanded together, value by value, not crossed


SPEC_KEYS = {"name", "description", "sweep", "vary", "set", "until", "replicates", "first_seed", "zip"}


def read_spec(path: Path) -> Spec:
    """The experiment spec of a TOML file, every key checked (one line naming the file and the key)."""
    import tomllib

    path = Path(path)
    try:
        doc = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise InputError(f"spec {path} does not exist") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError, OSError) as exc:
        raise InputError(f"spec {path} is not valid TOML: {exc}") from None
    unknown = set(doc) - SPEC_KEYS
    if unknown:
        raise InputError(f"spec {path}: unknown key(s) {', '.join(sorted(unknown))} (known: {', '.join(sorted(SPEC_KEYS))})")
    axes = doc.get("sweep", {})
    if not isinstance(axes, dict) or set(axes) - set(SWEPT):
        raise InputError(f"spec {path}: [sweep] takes lists for {', '.join(SWEPT)}")
    text = {k: ",".join(str(v) for v in (vals if isinstance(vals, list) else [vals])) for k, vals in axes.items()}
    vary = doc.get("vary", {})
    sets = doc.get("set", {})
    if not isinstance(vary, dict) or not all(isinstance(v, list) and v for v in vary.values()):
        raise InputError(f"spec {path}: [vary] maps config paths to non-empty lists of values")
    if not isinstance(sets, dict):
        raise InputError(f"spec {path}: [set] maps config paths to values")
    zipped = doc.get("zip", [])
    if not isinstance(zipped, list) or not all(isinstance(k, str) for k in zipped):
        raise InputError(f"spec {path}: zip is a list of [sweep] axes, e.g. [\"planner\", \"gsd\"]")
    return Spec(str(doc.get("name", path.stem)), str(doc.get("description", "")), text,
                tuple((k, tuple(str(x) for x in v)) for k, v in vary.items()),
                tuple(f"{k}={_toml_text(v)}" for k, v in sets.items()), str(doc.get("until", "evaluate")),
                int(doc.get("replicates", 0)), int(doc.get("first_seed", 0)), tuple(zipped))


def expand_spec(spec: Spec, extra_vary: list[tuple[str, list[str]]] = ()) -> list[tuple[str, RunConfig]]:
    """The runs of a spec on the default config: its [set] values applied, its axes and [vary] (and extra_vary)
    expanded, every value checked by its field's parser."""
    base = RunConfig()
    for assignment in spec.sets:
        base = apply_set(base, assignment)
    lists = {k: parse_list(spec.axes.get(k), k) for k in SWEPT}
    varies = [parse_vary(f"{p}=" + ";".join(v), base) for p, v in [*spec.vary, *extra_vary]]
    runs = expand(base, lists, varies, spec.zipped)
    return replicate(runs, spec.replicates, spec.first_seed) if spec.replicates else runs


def _toml_text(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, list):
        return ",".join(str(x) for x in v)
    return str(v)


def _name_part(path: str, text: str) -> str:
    """A folder-name part for a varied value: the field's last name and the value, safe characters only."""
    leaf = path.rsplit(".", 1)[-1]
    return leaf + "".join(c if c.isalnum() or c in ".-" else "-" for c in text)


def zipped_axes(lists: dict[str, list], zipped: tuple[str, ...] = ()) -> tuple[list[str], list[list[tuple]]]:
    """The swept axes in the order their values are combined, and their values as groups: each axis alone, the
    `zipped` ones (two or more swept axes with as many values each) together, value by value, where the first
    of them stands."""
    keys = [k for k in SWEPT if lists.get(k)]
    if not zipped:
        return keys, [[(v,) for v in lists[k]] for k in keys]
    if len(set(zipped)) != len(zipped) or len(zipped) < 2 or not set(zipped) <= set(keys):
        raise InputError(f"zip names two or more swept axes once each (swept here: {', '.join(keys)}); "
                         f"got {', '.join(zipped)}")
    if len({len(lists[k]) for k in zipped}) != 1:
        raise InputError("zip: the axes " + ", ".join(f"{k} ({len(lists[k])} values)" for k in zipped)
                         + " must have as many values each")
    at = keys.index(min(zipped, key=keys.index))
    alone = [k for k in keys if k not in zipped]
    groups = [[(v,) for v in lists[k]] for k in alone]
    groups.insert(at, list(zip(*[lists[k] for k in zipped])))
    return alone[:at] + list(zipped) + alone[at:], groups


def expand(base: RunConfig, lists: dict[str, list], varies: list[tuple[str, list[str]]] = (),
           zipped: tuple[str, ...] = ()) -> list[tuple[str, RunConfig]]:
    """Cartesian product of the swept lists (the `zipped` axes taken together, value by value) and the --vary
    values applied to `base`; names say what differs."""
    keys, groups = zipped_axes(lists, tuple(zipped))
    fixed = {PATHS[k] for k in keys if k in PATHS} | ({"plan.planner.geometry.forward"} if "overlap" in keys else set())
    clash = [p for p, _ in varies if p in fixed]
    if clash:
        raise InputError(f"--vary {clash[0]} is also swept by its own option; give it once")
    out = []
    for combo in itertools.product(*groups, *[[(v,) for v in vals] for _, vals in varies]):
        combo = [v for group in combo for v in group]
        fixed_combo, vary_combo = combo[:len(keys)], combo[len(keys):]
        cfg, parts = base, []
        for k, v in zip(keys, fixed_combo):
            if k == "overlap":
                cfg = set_path(set_path(cfg, "plan.planner.geometry.forward", v[0]), "plan.planner.geometry.side", v[1])
                parts.append(f"ov{round(v[0] * 100)}-{round(v[1] * 100)}")
            else:
                cfg = set_path(cfg, PATHS[k], v)
                parts.append(f"gsd{v:g}" if k == "gsd" else str(v if k != "scene" else Path(str(v)).name))
        for (path, _), text in zip(varies, vary_combo):
            cfg = apply_set(cfg, f"{path}={text}")
            parts.append(_name_part(path, text))
        out.append(("_".join(parts) or "run", cfg))
    names = [n for n, _ in out]
    if len(set(names)) != len(names):
        raise InputError("two runs of this sweep would share a folder name; give values that differ in their text")
    return out


def flown(out: Path) -> dict:
    """Time and energy of the simulated flight (flight/summary.json), empty before the flight."""
    p = RunPaths(out).flight_summary
    try:
        s = FlightSummary.read(p) if p.is_file() else None
    except InputError:           # a damaged summary is a missing one here; the fly stage reports it
        return {}
    return {} if s is None else {"flight_time_s": s.flight_time_s, "energy_j": s.energy_j}


def _one(out: str, cfg: RunConfig, until: str = "evaluate") -> dict:
    try:
        run_all(Path(out), cfg, until=until)
        timings = read_plan_timings(RunPaths(out))
        if until == "evaluate":
            return {**metrics(Path(out)), "flown": flown(Path(out)), "timings": timings}
        # a sweep that stops early (e.g. planning only) reports the plan's metrics
        plan = PlanRecord.from_json(RunPaths(out).plan_json).metrics
        return {"status": stopped_after(until), "n_images": plan["n_viewpoints"], "plan": plan, "timings": timings}
    except Exception as exc:            # a failed run is a row of the table, not the end of the sweep
        m = metrics(Path(out))
        return m if m else {"status": f"failed: {exc}"}


def row(name: str, cfg: RunConfig, m: dict, varied: tuple[str, ...] = ()) -> dict:
    """One table row of a run; `varied`: the --vary paths, each a column with the run's value."""
    plan = m.get("plan", {})
    g = lambda d, k: (m.get(d) or {}).get(k)  # noqa: E731
    pc = cfg.plan.planner
    return {"name": name, "scene": cfg.scene.source, "proxy": pc.proxy, "planner": pc.planner,
            "gsd_m": pc.geometry.gsd_m, "forward": pc.geometry.forward, "side": pc.geometry.side,
            "status": m.get("status"), "n_images": m.get("n_images"), "n_registered": m.get("n_registered"),
            "reconstructable": plan.get("reconstructable_fraction"), "predicted": plan.get("predicted_fraction"),
            "precision_0.1": g("precision", "0.1"),
            "precision_90_m": m.get("precision_90_m"), "recall_0.1": g("recall", "0.1"),
            "recall_90_m": m.get("recall_90_m"), "fscore_0.1": g("fscore", "0.1"),
            "fscore_buildings_0.1": ((m.get("without_ground") or {}).get("fscore") or {}).get("0.1"),
            "length_m": plan.get("path_length_m"),
            "time_s": plan.get("flight_time_s"), "energy_j": plan.get("energy_j"),
            "planning_s": g("timings", "planning_time_s"), "flown_time_s": g("flown", "flight_time_s"),
            "energy_flown_j": g("flown", "energy_j")} | {p: _plain(get_path(cfg, p)) for p in varied}


def _plain(v):
    return list(v) if isinstance(v, tuple) else v


def _ray_results(out: Path, runs, until: str, ray_address: str, progress) -> dict[str, dict]:
    try:
        import ray
    except ImportError:
        raise InputError("--ray-address needs Ray: pip install 'sgpg[cluster]'") from None
    ray.init(address=ray_address, log_to_driver=False)
    try:
        task = ray.remote(_one)
        refs = {task.remote(str(out / n), c, until): n for n, c in runs}
        results = {}
        for k, ref in enumerate(refs):
            results[refs[ref]] = ray.get(ref)
            if progress:
                progress(k + 1, len(runs), "runs")
        return results
    finally:
        ray.shutdown()


def run_sweep(out: Path, runs: list[tuple[str, RunConfig]], workers: int = 2, ray_address: str | None = None,
              progress=None, until: str = "evaluate", varied: tuple[str, ...] = ()) -> list[dict]:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    lock.acquire(RunPaths(out).lock_file)           # one sweep per folder; each run locks its own folder too
    try:
        return _sweep(out, runs, workers, ray_address, progress, until, varied)
    finally:
        lock.release(RunPaths(out).lock_file)


def _sweep(out: Path, runs, workers: int, ray_address: str | None, progress, until: str, varied) -> list[dict]:
    if ray_address:
        results = _ray_results(out, runs, until, ray_address, progress)
    else:
        results = {}
        with ProcessPoolExecutor(max_workers=max(1, workers)) as pool:
            futs = {pool.submit(_one, str(out / n), c, until): n for n, c in runs}
            for k, f in enumerate(as_completed(futs)):
                results[futs[f]] = f.result()
                if progress:
                    progress(k + 1, len(runs), "runs")
    rows = [row(n, c, results[n], varied) for n, c in runs]
    write_outputs(out, rows, [k for k in (*SWEPT, *varied) if len({str(_key(r, k)) for r in rows}) > 1], varied)
    return rows


def _key(r: dict, k: str):
    return {"gsd": r["gsd_m"], "overlap": f"{round(r['forward'] * 100)}-{round(r['side'] * 100)}"}.get(k, r.get(k))


def markdown_table(rows: list[dict]) -> str:
    def pct(v):
        return "-" if v is None else f"{100 * v:.2f}"

    def num(v, d=3):
        return "-" if v is None else f"{v:.{d}f}"

    def kj(v):
        return "-" if v is None else f"{v / 1000:.1f}"

    head = ("| run | overlap | #imgs | reconstructable % | precision 0.1 m % | precision 90% m | recall 0.1 m % | "
            "recall 90% m | F-score % | F buildings % | length m | time s | energy kJ | flown kJ | planning s |")
    lines = [head, "|" + "|".join([" --- "] * (head.count("|") - 1)) + "|"]
    for r in rows:
        failed = r["status"] and not Outcome.of(r["status"]).ok
        q = [pct(r["precision_0.1"]), num(r["precision_90_m"]), pct(r["recall_0.1"]), num(r["recall_90_m"]), pct(r["fscore_0.1"]),
             pct(r.get("fscore_buildings_0.1"))]
        if failed:
            q = [str(r["status"])] + [""] * 5
        lines.append(f"| {r['name']} | {round(r['forward'] * 100)}-{round(r['side'] * 100)}% | {r['n_images'] if r['n_images'] is not None else '-'} | "
                     f"{pct(r['reconstructable'])} | " + " | ".join(q) + f" | {num(r['length_m'], 0)} | {num(r['time_s'], 0)} | "
                     f"{kj(r['energy_j'])} | {kj(r.get('energy_flown_j'))} | {num(r['planning_s'], 1)} |")
    return "\n".join(lines) + "\n"


def write_outputs(out: Path, rows: list[dict], swept: list[str], varied: tuple[str, ...] = ()) -> None:
    with open(out / "sweep.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS + list(varied))
        w.writeheader()
        w.writerows(rows)
    (out / "sweep.md").write_text(markdown_table(rows))
    pareto.write(out, rows)
    replicates.write(out, rows)
    if not swept:
        return
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    metrics = ["n_images", "reconstructable", "predicted", "precision_0.1", "recall_0.1", "fscore_0.1", "fscore_buildings_0.1",
               "length_m", "energy_j"]
    for k in swept:
        xs = [str(_key(r, k)) for r in rows]
        fig, axes = plt.subplots(1, len(metrics), figsize=(3.2 * len(metrics), 3.2), dpi=100)
        for ax, mname in zip(axes, metrics):
            ys = [r.get(mname) if r.get(mname) is not None else float("nan") for r in rows]
            ax.plot(range(len(xs)), ys, "o-")
            ax.set_xticks(range(len(xs)))
            ax.set_xticklabels(xs, rotation=45, fontsize=7)
            ax.set_title(mname, fontsize=9)
        fig.suptitle(f"metrics against {k}")
        fig.tight_layout()
        fig.savefig(out / f"sweep_{k.rsplit('.', 1)[-1]}.png")
        plt.close(fig)
