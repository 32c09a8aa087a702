"""Lazy exports of a subpackage: its public names are imported from their module on first use.

So ``import smarpod_pin`` does not pay for CasADi, meshcat, trimesh or scipy.stats until a
name that needs them is used (``from smarpod_pin.dgm import CasadiDGM`` imports the CasADi
module then, and only then). Used by the subpackages' ``__init__`` (PEP 562).
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
from collections.abc import Callable
from types import ModuleType
from typing import Any

Getattr = Callable[[str], Any]


def lazy_exports(package: str, exports: dict[str, str]) -> tuple[Getattr, Callable[[], list[str]]]:
    """``(__getattr__, __dir__)`` for ``package`` exporting ``exports``: name -> submodule (``".x"``)."""
    namespace = importlib.import_module(package).__dict__

    def getattr_(name: str) -> Any:
        module = exports.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(module, package), name)
        namespace[name] = value  # the next access is a plain attribute
        return value

    def dir_() -> list[str]:
        return sorted(set(namespace) | set(exports))

    return getattr_, dir_


def lazy_module(name: str) -> ModuleType:
    """Module ``name``, executed on its first attribute access (:class:`importlib.util.LazyLoader`).

    The module already imported is returned as it is.
    """
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.find_spec(name)
    if spec is None or spec.loader is None:  # pragma: no cover - a name of this package
        raise ImportError(f"no module named {name!r}")
    loader = importlib.util.LazyLoader(spec.loader)
    spec.loader = loader
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    loader.exec_module(module)
    return module
