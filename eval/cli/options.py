"""Command-line options generated from the config tree (eval.config.RunConfig).

Every field with a `flag` in its metadata (sgpg.options.opt) becomes `--flag` on each command that
runs its stage, with the field's help text and default; `--set PATH=VALUE` reaches every other
field (`--set plan.planner.route.iterations=20`). argparse is built here rather than by a generic
dataclass-CLI library (e.g. tyro) so that the flags keep their established short names (`--gsd`,
not `--plan.planner.geometry.gsd-m`), one flag can fill two fields (`--overlap 66-33`), and parse
errors keep our one-line messages.
"""

from __future__ import annotations

import argparse
import dataclasses
import json

from eval.config import SEEDS, RunConfig
from eval.overrides import apply_set, assign, base_type, value_parser
from sgpg.errors import InputError
from sgpg.options import get_path, leaves, set_path


class UsageError(InputError):
    """A command line that argparse refused."""


class Parser(argparse.ArgumentParser):
    def error(self, message: str):          # one line, exit 2 (through main), never argparse's usage block
        raise UsageError(f"{self.prog}: {message}")


def _argparse_type(parse):
    def convert(text):
        try:
            return parse(text)
        except InputError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
    convert.__name__ = getattr(parse, "__name__", "value")
    return convert


def _help(field, default) -> str:
    text = field.metadata.get("help", "")
    if default is not None and not dataclasses.is_dataclass(default):
        text += f" (default {default})" if not isinstance(default, bool) else ""
    return text.replace("%", "%%")


def add_section_flags(p: argparse.ArgumentParser, sections: tuple[str, ...], skip: tuple[str, ...] = (),
                      defaults: RunConfig | None = None) -> None:
    """Add a --flag for every flagged field of the given RunConfig sections."""
    defaults = defaults or RunConfig()
    group = p.add_argument_group("stage options (from the config tree; --set PATH=VALUE for the others)")
    for path, f, t in leaves(RunConfig):
        if path.split(".")[0] not in sections or f.metadata.get("derived"):
            continue
        flag, negate = f.metadata.get("flag"), f.metadata.get("negate")
        if not flag and not negate or flag in skip:
            continue
        dest = path.replace(".", "__")
        default = get_path(defaults, path)
        kw = dict(dest=dest, default=argparse.SUPPRESS, help=_help(f, default))
        if base_type(t) is bool:
            if flag:           # --flag and --no-flag
                group.add_argument(f"--{flag}", action=argparse.BooleanOptionalAction, **kw)
            else:
                kw["help"] = f.metadata.get("negate_help") or f"turn off: {kw['help']}"
                group.add_argument(f"--{negate}", action="store_false", **kw)
            continue
        choices = f.metadata.get("choices")
        group.add_argument(f"--{flag}", type=_argparse_type(value_parser(f, t)), choices=choices,
                           metavar=f.metadata.get("metavar") or (None if choices else "X"), **kw)


def config_from_args(args: argparse.Namespace, base: RunConfig, seed_sections: tuple[str, ...] = ()) -> RunConfig:
    """`base` with --seed (every seed of `seed_sections`), then the generated flags, then --set applied."""
    cfg = base
    if getattr(args, "seed", None) is not None:
        for section in seed_sections:
            if section in SEEDS:
                cfg = set_path(cfg, SEEDS[section], args.seed)
    for path, f, t in leaves(RunConfig):
        dest = path.replace(".", "__")
        if hasattr(args, dest):
            cfg = assign(cfg, path, f, getattr(args, dest))
    for assignment in getattr(args, "set", None) or []:
        cfg = apply_set(cfg, assignment)
    return cfg


def describe(cfg: RunConfig) -> str:
    """The config tree as JSON (what --print-config shows)."""
    return json.dumps(dataclasses.asdict(cfg), indent=1, default=str)


def add_common_run_flags(p: argparse.ArgumentParser) -> None:
    p.add_argument("--set", action="append", metavar="PATH=VALUE",
                   help="set any field of the config tree, e.g. plan.planner.route.iterations=20 (repeatable)")
    p.add_argument("--print-config", action="store_true", help="print the effective config tree as JSON and exit")
