"""PATH=VALUE overrides of the config tree (eval.config.RunConfig), each value parsed and checked by the
field's own parser: `--set` on every command, `sgpg sweep --vary`, and the generated flags."""

from __future__ import annotations

import dataclasses
import types
import typing

from eval.config import RunConfig
from sgpg.errors import InputError
from sgpg.options import leaves, set_path
from sgpg.parsing import parse_bool, parse_floats


def base_type(t):
    """The non-None type of an annotation (float | None -> float)."""
    if typing.get_origin(t) in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(t) if a is not type(None)]
        return args[0] if len(args) == 1 else str
    return t


def value_parser(field: dataclasses.Field, t):
    """text -> value for a leaf field; InputError with a readable message on bad text."""
    if field.metadata.get("parse"):
        return field.metadata["parse"]
    t = base_type(t)
    if t is bool:
        return parse_bool
    if typing.get_origin(t) is tuple:
        n = len(typing.get_args(t))
        return lambda s: parse_floats(s, n, field.name, broadcast=False)
    if t in (int, float):
        def num(s, t=t):
            try:
                return t(s)
            except ValueError:
                raise InputError(f"--{field.metadata.get('flag') or field.name}: expected {t.__name__}, got {s!r}") from None
        return num
    return str


def _leaf(path: str):
    for p, f, t in leaves(RunConfig):
        if p == path:
            return f, t
    raise InputError(f"--set: no option {path!r} (see `sgpg run --print-config`)")


def apply_set(cfg: RunConfig, assignment: str) -> RunConfig:
    path, eq, text = assignment.partition("=")
    if not eq or not path.strip():
        raise InputError(f"--set expects PATH=VALUE, got {assignment!r}")
    path = path.strip()
    f, t = _leaf(path)
    if f.metadata.get("derived"):
        raise InputError(f"--set: {path} is set by the pipeline itself")
    value = value_parser(f, t)(text.strip())
    choices = f.metadata.get("choices")
    if choices and value not in choices:
        raise InputError(f"--set: {path} must be one of {', '.join(map(str, choices))}, got {value!r}")
    return assign(cfg, path, f, value)


def assign(cfg: RunConfig, path: str, f, value) -> RunConfig:
    sets = f.metadata.get("sets")
    if sets:
        parent = path.rsplit(".", 1)[0]
        for name, v in zip(sets, value):
            cfg = set_path(cfg, f"{parent}.{name}", v)
        return cfg
    return set_path(cfg, path, value)
