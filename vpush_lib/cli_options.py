"""Command-line options derived from configuration dataclasses: each option is declared once, on its field.

A field that the command line sets carries ``dataclasses.field(metadata={"help": ...})``, and where
the option's name is not the field's name with ``-`` for ``_``, a ``"flag"`` (a fixed-length tuple
field may name one flag per element: ``("impulse-min", "impulse-max")``). :class:`FieldOptions`
adds one argparse option per such field and builds the field values back from the parsed namespace.
The option's type follows the annotation:

* ``int``, ``float``, ``str``: that type; ``X | None``: the same, unset by default.
* ``bool``: ``--x`` (``store_true``) when the default is ``False``, ``--no-x`` when it is ``True``.
* ``tuple[X, ...]``, ``list[X]``: a comma list; ``tuple[X, X]`` with one flag per element: one option each.
* ``dict[str, float]``: a comma list of ``key`` or ``key=weight`` (weight 1 when left out).
* any of these with ``metadata["type"]``: that callable parses the text instead (e.g. a number or
  ``none``).

A command states each field it does not expose, with the reason (``not_options``): a field neither
exposed nor listed is an error, so that a new field needs a decision.
"""

from __future__ import annotations

import argparse
import dataclasses
import types
import typing
from collections.abc import Mapping
from typing import Any

from .errors import ParameterError

__all__ = ["FieldOptions", "comma_list", "comma_weights", "field_flags"]


def comma_list(kind: type) -> typing.Callable[[str], tuple]:
    """An argparse ``type``: ``"1,2.5"`` -> ``(1.0, 2.5)`` with ``kind=float``."""

    def parse(text: str) -> tuple:
        return tuple(kind(v) for v in text.split(",") if v.strip())

    parse.__name__ = f"comma list of {kind.__name__}"
    return parse


def comma_weights(text: str) -> dict[str, float]:
    """An argparse ``type``: ``"pelvis,torso=0.5"`` -> ``{"pelvis": 1.0, "torso": 0.5}``."""
    out = {}
    for item in (v.strip() for v in text.split(",")):
        if item:
            key, _, weight = item.partition("=")
            out[key.strip()] = float(weight) if weight else 1.0
    return out


comma_weights.__name__ = "comma list of key[=weight]"


def _unwrap(tp) -> tuple[Any, bool]:
    """``(type, optional)``: ``float | None`` -> ``(float, True)``."""
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if len(args) == 1:
            return args[0], len(args) < len(typing.get_args(tp))
    return tp, False


def _flags(f: dataclasses.Field) -> tuple[str, ...]:
    flag = f.metadata.get("flag", f.name.replace("_", "-"))
    return tuple(flag) if isinstance(flag, (tuple, list)) else (flag,)


def field_flags(cls: type) -> dict[str, tuple[str, ...]]:
    """Field name -> its option names (``--`` left out) for each field of ``cls`` with a ``"help"``."""
    return {f.name: _flags(f) for f in dataclasses.fields(cls) if "help" in f.metadata}


def _default(f: dataclasses.Field):
    if f.default is not dataclasses.MISSING:
        return f.default
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    raise ParameterError(f"{f.name}: a field without a default cannot be an optional option")


def _shown(value) -> str:
    if value is None:
        return "unset"
    if isinstance(value, dict):
        return ",".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in value.items()) or "none"
    if isinstance(value, (tuple, list)):
        return ",".join(f"{v:g}" if isinstance(v, float) else str(v) for v in value) or "none"
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


class FieldOptions:
    """The options of one configuration dataclass.

    Args:
        cls: the dataclass.
        not_options: each field without a ``"help"``, with the reason it is not an option.
        overrides: ``False``: each option's default is the field's default and :meth:`values`
            returns every exposed field. ``True``: the options are unset by default and
            :meth:`values` returns only those given (for a ``dict`` of overrides of ``cls``'s
            defaults, such as ``TrainConfig.env``).
        defaults: the defaults shown in the help instead of the field's (with ``overrides``: the
            values that an unset option stands for).
    """

    def __init__(self, cls: type, not_options: Mapping[str, str], *, overrides: bool = False,
                 defaults: Mapping[str, Any] | None = None):
        self.cls, self.overrides, self.defaults = cls, overrides, dict(defaults or {})
        fields = {f.name: f for f in dataclasses.fields(cls)}
        self.flags = field_flags(cls)
        both = sorted(set(self.flags) & set(not_options))
        neither = sorted(set(fields) - set(self.flags) - set(not_options))
        unknown = sorted(set(not_options) - set(fields))
        if both or neither or unknown:
            raise ParameterError(f"{cls.__name__}: fields both options and not ({both}), neither ({neither}), "
                             f"listed but not fields ({unknown})")
        self.not_options = dict(not_options)
        hints = typing.get_type_hints(cls)
        self.fields = {name: fields[name] for name in self.flags}
        self.hints = {name: hints[name] for name in self.flags}

    def dests(self, name: str) -> tuple[str, ...]:
        """The namespace attributes of a field's options."""
        return tuple(flag.replace("-", "_") for flag in self.flags[name])

    def add_to(self, parser: Any) -> None:
        """Add to ``parser`` (an ``ArgumentParser`` or one of its argument groups) one option per exposed
        field (one per element for a tuple with a flag per element)."""
        for name, f in self.fields.items():
            tp, _ = _unwrap(self.hints[name])  # an optional field is unset (None) by default either way
            default = self.defaults.get(name, _default(f))
            helps = f.metadata["help"]
            text = "; ".join(helps) if isinstance(helps, (tuple, list)) else helps
            text = text.replace("%", "%%")
            flags = self.flags[name]
            if tp is bool:
                flag = flags[0] if not default else f"no-{flags[0]}"
                parser.add_argument(f"--{flag}", dest=self.dests(name)[0], default=None if self.overrides else default,
                                    action="store_false" if default else "store_true", help=text)
                continue
            origin, args = typing.get_origin(tp), typing.get_args(tp)
            if len(flags) > 1:  # a fixed-length tuple, one option per element
                if origin is not tuple or len(args) != len(flags) or Ellipsis in args:
                    raise ParameterError(f"{self.cls.__name__}.{name}: {len(flags)} flags need a tuple of {len(flags)}")
                for i, (flag, dest) in enumerate(zip(flags, self.dests(name))):
                    part = helps[i] if isinstance(helps, (tuple, list)) else text
                    parser.add_argument(f"--{flag}", dest=dest, type=args[i], metavar=dest.upper(),
                                        default=None if self.overrides else default[i],
                                        help=f"{part.replace('%', '%%')} [default: {_shown(default[i])}]")
                continue
            if "type" in f.metadata:
                kind = f.metadata["type"]
            elif origin in (tuple, list):
                kind = comma_list(args[0] if args else str)
            elif origin is dict:
                kind = comma_weights
            elif tp in (int, float, str):
                kind = tp
            else:
                raise ParameterError(f"{self.cls.__name__}.{name}: no option type for {tp!r}")
            parser.add_argument(f"--{flags[0]}", dest=self.dests(name)[0], type=kind, metavar=self.dests(name)[0].upper(),
                                default=None if self.overrides else default,
                                help=f"{text} [default: {_shown(default)}]")

    def values(self, args: argparse.Namespace) -> dict[str, Any]:
        """Field name -> value from ``args`` (with ``overrides``: only the options given)."""
        out = {}
        for name in self.fields:
            got = [getattr(args, dest) for dest in self.dests(name)]
            if len(got) > 1:
                if self.overrides and all(v is None for v in got):
                    continue
                base = self.defaults.get(name, _default(self.fields[name]))
                out[name] = tuple(b if v is None else v for v, b in zip(got, base))
            elif not (self.overrides and got[0] is None):
                value = got[0]
                if isinstance(value, tuple) and typing.get_origin(_unwrap(self.hints[name])[0]) is list:
                    value = list(value)
                out[name] = value
        return out

    def build(self, args: argparse.Namespace, **extra):
        """``cls(**values(args), **extra)``."""
        return self.cls(**self.values(args), **extra)
