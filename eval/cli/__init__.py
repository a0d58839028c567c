"""The `sgpg` command line (the top layer: it may import every package; nothing imports it).

Exit codes: 0 done; 1 a quality gate failed (regress, a run whose result is not "ok", a crashed
flight); 2 the input is wrong (one line on stderr); 3 an internal error (one line naming the log
file that holds the traceback); 130 interrupted.
"""

from __future__ import annotations

import logging
import sys
import tempfile
import time
import traceback
from pathlib import Path

from sgpg.contract.paths import RunPaths
from sgpg.errors import SgpgError

log = logging.getLogger("sgpg")

EXIT_OK, EXIT_GATE, EXIT_INPUT, EXIT_INTERNAL, EXIT_INTERRUPTED = 0, 1, 2, 3, 130


def _run_folder(args) -> Path | None:
    for name in ("out", "run"):
        v = getattr(args, name, None)
        if v is not None and Path(v).is_dir() and getattr(args, "command", "") != "scene":
            return Path(v)
    return None


def _setup_logging(verbosity: int, run: Path | None) -> None:
    from eval.cli.progress import TqdmHandler

    root = logging.getLogger()
    for h in list(root.handlers):
        root.removeHandler(h)
    console = TqdmHandler()
    console.setLevel(logging.WARNING - 10 * min(verbosity, 2))
    console.setFormatter(logging.Formatter("sgpg: %(levelname)s: %(message)s"))
    root.addHandler(console)
    root.setLevel(logging.DEBUG if verbosity >= 2 else logging.INFO)
    if run is not None:
        fh = logging.FileHandler(RunPaths(run).log_file)
        fh.setLevel(logging.INFO)
        fh.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))
        root.addHandler(fh)
    for noisy in ("matplotlib", "PIL", "trimesh", "numba"):
        logging.getLogger(noisy).setLevel(logging.WARNING)


def _crash_log(args, exc: BaseException) -> Path:
    run = _run_folder(args) if args is not None else None
    stamp = time.strftime("%Y%m%d-%H%M%S")
    path = (run / f"sgpg-error-{stamp}.log") if run else Path(tempfile.gettempdir()) / f"sgpg-error-{stamp}.log"
    path.write_text(f"sgpg {' '.join(sys.argv[1:])}\n\n" + "".join(traceback.format_exception(exc)))
    return path


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return text or type(exc).__name__


def main(argv: list[str] | None = None) -> int:
    from eval.cli.options import UsageError
    from eval.cli.parser import build_parser
    from eval.pipeline.stage import StageFailed

    args = None
    try:
        args = build_parser().parse_args(argv)
        _setup_logging(args.verbose, _run_folder(args))
        return int(args.func(args) or 0)
    except StageFailed as exc:
        print(f"sgpg: failed: {_one_line(exc)}", file=sys.stderr)
        return EXIT_GATE
    except UsageError as exc:
        print(f"sgpg: error: {_one_line(exc).removeprefix('sgpg: ')}", file=sys.stderr)
        return EXIT_INPUT
    except SgpgError as exc:
        print(f"sgpg: error: {_one_line(exc)}", file=sys.stderr)
        return EXIT_INPUT
    except KeyboardInterrupt:
        print("sgpg: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except SystemExit as exc:          # --help and --version
        return int(exc.code or 0)
    except Exception as exc:           # a bug: the traceback goes to a file, the user gets one line
        path = _crash_log(args, exc)
        print(f"sgpg: internal error: {_one_line(exc)[:200]} (traceback in {path})", file=sys.stderr)
        return EXIT_INTERNAL


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
