"""One sweep run twice, for example in worker processes and on a Ray cluster (issue 30, item 4: the same
sweep runs on a Ray cluster unchanged): per run, are the plan and the photographs the same byte for byte, and how
far apart are the scores? Where the photographs are the same, the scores differ by the reconstruction's own noise
(COLMAP's threads are not deterministic), which this measures too.

    sgpg sweep --spec bench/experiments/specs/paper_real.toml --out RUNS/pool --workers 2
    ray start --head --num-cpus=2 --port=6391
    sgpg sweep --spec bench/experiments/specs/paper_real.toml --out RUNS/ray --ray-address 127.0.0.1:6391
    python -m bench.experiments.sweep_repeat RUNS/pool RUNS/ray --name paper_ray --note "..."

Reads the run folders only (the runs flown in both; their scores once both are evaluated); writes
bench/results/NAME.json.
"""

from __future__ import annotations

import argparse
import hashlib
import math
from pathlib import Path

from bench.common import write, yes

FIELDS = ("fscore", "precision", "recall")


def _bytes(path: Path) -> bytes | None:
    return path.read_bytes() if path.is_file() else None


def _same(x, y) -> bool:
    """Both there and equal."""
    return x is not None and x == y


def photographs_digest(run: Path) -> str | None:
    """One digest over the flight's photographs (names and bytes, in name order), None without any."""
    images = sorted((run / "flight" / "images").glob("*"))
    if not images:
        return None
    h = hashlib.sha1()
    for p in images:
        h.update(p.name.encode())
        with open(p, "rb") as f:
            h.update(hashlib.file_digest(f, "sha1").digest())
    return h.hexdigest()


def _scores(run: Path) -> dict:
    import json

    p = run / "metrics.json"
    m = json.loads(p.read_text()) if p.is_file() else {}
    return {"status": m.get("status"), "n_registered": m.get("n_registered"),
            **{k: (m.get(k) or {}).get("0.1") for k in FIELDS}}


def compare(a: Path, b: Path) -> dict:
    """The two runs of one configuration side by side."""
    sa, sb = _scores(a), _scores(b)
    return {"run": a.name, "plan_identical": _same(_bytes(a / "plan.json"), _bytes(b / "plan.json")),
            "captures_identical": _same(_bytes(a / "flight" / "captures.json"), _bytes(b / "flight" / "captures.json")),
            "photographs_identical": _same(photographs_digest(a), photographs_digest(b)),
            "first": sa, "second": sb,
            "fscore_difference": None if None in (sa["fscore"], sb["fscore"]) else sb["fscore"] - sa["fscore"]}


def spread(diffs: list[float]) -> dict:
    """Mean, sd and largest size of the second-less-first differences, and the sd of one run's F that they
    imply (the difference of two independent runs has sqrt 2 times one run's sd)."""
    n = len(diffs)
    if n < 2:
        return {"n": n}
    mean = sum(diffs) / n
    sd = math.sqrt(sum((d - mean) ** 2 for d in diffs) / (n - 1))
    return {"n": n, "mean": mean, "sd": sd, "max_abs": max(abs(d) for d in diffs), "one_run_sd": sd / math.sqrt(2)}


def _wall(sweep: Path) -> float | None:
    import json

    from bench.experiments.paper_real import _span, study_wall_s

    spans = []
    for run in sorted(p for p in sweep.iterdir() if (p / "stages.json").is_file()):
        spans.append(_span(json.loads((run / "stages.json").read_text()).get("stages", {})))
    return study_wall_s(spans)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("first", type=Path, help="the sweep folder of the first run (e.g. worker processes)")
    ap.add_argument("second", type=Path, help="the sweep folder of the second (e.g. on Ray)")
    ap.add_argument("--name", default="sweep_repeat", help="the result's name (bench/results/NAME.json)")
    ap.add_argument("--note", default="", help="how the two were run")
    ap.add_argument("--title", default="One sweep run twice", help="the results page's heading for it")
    ap.add_argument("--shared", action="store_true", help="the second ran beside other work or across sessions: "
                    "its wall clock is kept but not shown as the sweep's time")
    a = ap.parse_args()
    names = sorted({p.name for p in a.first.iterdir() if (p / "flight" / "captures.json").is_file()}
                   & {p.name for p in a.second.iterdir() if (p / "flight" / "captures.json").is_file()})
    rows = [compare(a.first / n, a.second / n) for n in names]
    asked = len({p.name for p in a.first.iterdir() if (p / "stages.json").is_file()})
    same = [r["fscore_difference"] for r in rows if r["photographs_identical"] and r["fscore_difference"] is not None]
    write(a.name, {"title": a.title, "first": str(a.first), "second": str(a.second), "note": a.note, "rows": rows,
                   "plans_identical": sum(r["plan_identical"] for r in rows),
                   "photographs_identical": sum(r["photographs_identical"] for r in rows), "n": len(rows),
                   "n_runs_of_first": asked,
                   "fscore_difference_on_identical_photographs": spread(same),
                   "wall_s": {"first": _wall(a.first), "second": _wall(a.second)}, "wall_comparable": not a.shared})


def complete(d: dict) -> bool:
    """Whether a stored repeat holds every run of the first sweep, each scored both times (only then do its wall
    clocks compare whole sweeps)."""
    return d["n"] == d.get("n_runs_of_first", d["n"]) and all(r["fscore_difference"] is not None for r in d["rows"])


def summary_rows(load) -> list[tuple[str, str, str, str, str]]:
    out = []
    for name in ("paper_ray",):
        d = load(name)
        if not d:
            continue
        s, wall = d["fscore_difference_on_identical_photographs"], d["wall_s"]
        noise = (f"; F on Ray less F in processes {100 * s['mean']:+.2f} pt (sd {100 * s['sd']:.2f}, largest "
                 f"{100 * s['max_abs']:.2f}): one reconstruction's own sd {100 * s['one_run_sd']:.2f} pt"
                 if s.get("n", 0) >= 2 else "")
        if not d.get("wall_comparable", True):
            hours = "; its wall clock not a speed figure (shared machine)"
        else:
            hours = "" if wall["second"] is None or not complete(d) else f"; {wall['second'] / 3600:.2f} h on Ray"
        scored = sum(r["fscore_difference"] is not None for r in d["rows"])
        what = (f"the paper_real sweep again on a local Ray cluster (2 CPUs), the {d['n']} of its "
                f"{d.get('n_runs_of_first', d['n'])} runs flown on both ({scored} scored on both): plans and "
                "photographs the same byte for byte as in worker processes")
        out.append((name, what, f"{d['n']} of {d['n']}",
                    f"plans {d['plans_identical']}, photographs {d['photographs_identical']} of {d['n']}" + noise + hours,
                    yes(d["n"] > 0 and d["plans_identical"] == d["photographs_identical"] == d["n"])))
    return out


if __name__ == "__main__":
    main()
