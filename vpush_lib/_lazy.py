"""Lazy public names for a package (PEP 562): a name is imported from its module on first access.

The packages list their modules' public names without importing the modules, so that importing one
module (``vpush_lib.sim.pushes``) does not import its neighbours, and ``import vpush_lib`` stays light
(no simulator, torch or plotly until they are used).
"""

from __future__ import annotations

import importlib
import sys
from typing import Any, Callable

__all__ = ["attach"]


def attach(package: str, table: dict[str, str]) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """``(__getattr__, __dir__)`` for ``package``: ``table`` maps each public name to the module that
    defines it, relative to the package (``".robot"``), or to ``"module:attribute"`` where the
    package's name differs from the module's; the value is cached in the package."""

    def __getattr__(name: str) -> Any:
        try:
            module, _, attr = table[name].partition(":")
        except KeyError:
            raise AttributeError(f"module {package!r} has no attribute {name!r}") from None
        value = getattr(importlib.import_module(module, package), attr or name)
        setattr(sys.modules[package], name, value)
        return value

    def __dir__() -> list[str]:
        return sorted(set(vars(sys.modules[package])) | set(table))

    return __getattr__, __dir__
