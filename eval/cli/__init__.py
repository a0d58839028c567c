"""The `sgpg` command line (the top layer: it may import every package; nothing imports it).

Exit codes: 0 done; 1 a quality gate failed (regress, check, a run whose result is not "ok", a crashed
flight); 2 the input or the environment is wrong (one line on stderr: a bad file or option, a folder in
use by another sgpg, a read-only or full disk, a path that is a file); 3 an internal error, a bug (one
line naming the log file that holds the traceback); 130 interrupted.
"""

from __future__ import annotations

import errno
import logging
import os
import sys
import tempfile
import time
import traceback
from pathlib import Path

from eval.cli.logs import RUN_LOG
from sgpg.errors import SgpgError

log = logging.getLogger("sgpg")

EXIT_OK, EXIT_GATE, EXIT_INPUT, EXIT_INTERNAL, EXIT_INTERRUPTED = 0, 1, 2, 3, 130
# the machine's or the user's environment, not a bug: a read-only or full disk, a path that is a file, no permission
ENVIRONMENT_ERRNOS = {errno.EACCES, errno.EPERM, errno.EROFS, errno.ENOSPC, errno.EDQUOT, errno.ENOTDIR, errno.EISDIR,
                      errno.EEXIST, errno.ENAMETOOLONG, errno.EMFILE, errno.ENFILE, errno.EFBIG, errno.EIO}


def environment_problem(exc: BaseException) -> str | None:
    """One line for an OSError of the environment (its cause, the file), None for anything else."""
    while exc is not None and not isinstance(exc, OSError):
        exc = exc.__cause__ or exc.__context__
    if exc is None or exc.errno not in ENVIRONMENT_ERRNOS:
        return None
    where = f": {exc.filename}" if exc.filename else ""
    return f"{exc.strerror or os.strerror(exc.errno)}{where}"


def _run_folder(args) -> Path | None:
    for name in ("out", "run"):
        v = getattr(args, name, None)
        if v is not None and Path(v).is_dir() and getattr(args, "command", "") != "scene":
            return Path(v)
    return None


def _crash_log(args, exc: BaseException) -> Path:
    """The traceback's file: in the run folder when this command was writing there, else in the temporary folder."""
    run = _run_folder(args) if args is not None and RUN_LOG.file is not None else None
    stamp = time.strftime("%Y%m%d-%H%M%S")
    path = (run / f"sgpg-error-{stamp}.log") if run else Path(tempfile.gettempdir()) / f"sgpg-error-{stamp}.log"
    path.write_text(f"sgpg {' '.join(sys.argv[1:])}\n\n" + "".join(traceback.format_exception(exc)))
    return path


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return text or type(exc).__name__


def main(argv: list[str] | None = None) -> int:
    from eval.cli.logs import setup_logging
    from eval.cli.options import UsageError
    from eval.cli.parser import build_parser
    from eval.pipeline.stage import StageFailed

    args = None
    try:
        args = build_parser().parse_args(argv)
        setup_logging(args.verbose)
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
    except BrokenPipeError:            # the reader went away (`sgpg regress ... | head`): nothing more to say
        import io
        import os

        try:                           # later writes (and the interpreter's flush at exit) go nowhere
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        except (OSError, ValueError, io.UnsupportedOperation):
            pass
        return 0
    except SystemExit as exc:          # --help and --version
        return int(exc.code or 0)
    except Exception as exc:           # the environment (exit 2), or a bug: its traceback in a file, one line
        problem = environment_problem(exc)
        if problem:
            print(f"sgpg: error: {problem}", file=sys.stderr)
            return EXIT_INPUT
        try:
            path = _crash_log(args, exc)
        except OSError:
            path = _crash_log(None, exc)
        print(f"sgpg: internal error: {_one_line(exc)[:200]} (traceback in {path})", file=sys.stderr)
        return EXIT_INTERNAL


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
