"""Command lines derived from option dataclasses: each option is written once, in its dataclass.

A field becomes ``--field-name`` with the field's type and default; ``field(metadata=...)`` may add
``help``, ``choices``, ``flag`` (another spelling), ``metavar``, ``required``, and for numbers their
range: ``min`` (inclusive, default 0: counts, sizes, seconds), ``above`` (exclusive) and ``max``.
``exists=True`` on a path field: the path must exist. Booleans that default to False become
switches, those that default to True get ``--no-…``. Fields typed ``X | None`` take an X. A value
out of range is refused while parsing, in argparse's one-line error (exit status 2).
"""

from __future__ import annotations

import argparse
import dataclasses
import types
import typing
from collections.abc import Iterable
from pathlib import Path
from typing import Any, TypeVar

T = TypeVar("T")
_SCALARS = (int, float, str, Path)


def _scalar(hint: Any) -> type:
    """The argparse type of a field: X for X and X | None."""
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(hint) if a is not type(None)]
        hint = args[0] if len(args) == 1 else str
    if hint not in (*_SCALARS, bool):
        raise TypeError(f"no command-line form for {hint!r}")
    return hint


class Bounded:
    """An argparse ``type``: the number, refused outside ``[low, high]`` (``above``: strictly)."""

    def __init__(self, kind: type, low: float | None, above: float | None, high: float | None) -> None:
        self.kind, self.low, self.above, self.high = kind, low, above, high
        self.__name__ = kind.__name__  # argparse says "invalid int value: 'x'"

    def __call__(self, text: str) -> Any:
        value = self.kind(text)
        if value != value or (self.above is not None and value <= self.above):  # NaN too
            raise argparse.ArgumentTypeError(f"must be > {self.above:g}, got {text}")
        if self.low is not None and value < self.low:
            raise argparse.ArgumentTypeError(f"must be >= {self.low:g}, got {text}")
        if self.high is not None and value > self.high:
            raise argparse.ArgumentTypeError(f"must be <= {self.high:g}, got {text}")
        return value


class ExistingPath:
    """An argparse ``type``: a path that must exist (the message names the nearest match)."""

    __name__ = "path"

    def __init__(self, kind: str) -> None:
        self.kind = kind

    def __call__(self, text: str) -> Path:
        from tacforcing.client.errors import missing_path

        path = Path(text).expanduser()
        if not path.exists():
            raise argparse.ArgumentTypeError(str(missing_path(self.kind, path)))
        return path


def _type(kind: type, meta: Any) -> Any:
    if kind in (int, float):
        above = meta.get("above")
        return Bounded(kind, meta.get("min", None if above is not None else 0), above, meta.get("max"))
    if kind is Path and meta.get("exists"):
        return ExistingPath(meta.get("kind", "file or folder"))
    return kind


def flag(f: dataclasses.Field) -> str:
    return "--" + f.metadata.get("flag", f.name.replace("_", "-"))


def _default(f: dataclasses.Field) -> Any:
    if f.default is not dataclasses.MISSING:
        return f.default
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    return None


def add_options(
    parser: argparse.ArgumentParser | argparse._ArgumentGroup, cls: type, *, skip: Iterable[str] = ()
) -> None:
    """Add one flag per field of the dataclass ``cls`` (except ``skip``)."""
    hints, skipped = typing.get_type_hints(cls), set(skip)
    for f in dataclasses.fields(cls):
        if f.name in skipped or not f.init:
            continue
        kind, default, meta = _scalar(hints[f.name]), _default(f), f.metadata
        required = meta.get(
            "required", f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
        )
        shown = (
            meta.get("help")
            if required or default is None
            else f"{meta.get('help', '')} (default: {default})".strip()
        )
        if kind is bool:
            action = argparse.BooleanOptionalAction if default else "store_true"
            parser.add_argument(
                flag(f), dest=f.name, action=action, default=bool(default), help=meta.get("help")
            )
            continue
        parser.add_argument(
            flag(f),
            dest=f.name,
            type=_type(kind, meta),
            default=default,
            required=required,
            choices=meta.get("choices"),
            metavar=meta.get("metavar"),
            help=shown,
        )


def default_of(cls: type, name: str) -> Any:
    """The default of field ``name`` of the dataclass ``cls`` (to reuse it, not restate it)."""
    return _default(cls.__dataclass_fields__[name])  # type: ignore[attr-defined]


def options_from(args: argparse.Namespace, cls: type[T], **overrides: Any) -> T:
    """An instance of ``cls`` from the parsed flags that :func:`add_options` added (plus ``overrides``)."""
    names = {f.name for f in dataclasses.fields(cls) if f.init}  # type: ignore[arg-type]
    values = {k: v for k, v in vars(args).items() if k in names}
    return cls(**{**values, **overrides})
