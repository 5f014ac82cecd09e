"""Lazy imports, so that ``panav --help`` and ``panav info`` do not pay for numba, scipy and the readers.

Two tools:

- :func:`lazy_module`: a stand-in for a module, imported on first attribute access,
  for a heavy module used only inside functions (``_kernels = lazy_module("panav.maps._kernels")``).
- :func:`lazy_exports`: the ``__getattr__`` and ``__dir__`` of a package whose
  ``__init__`` re-exports names of its modules (PEP 562): ``from panav.maps import
  build_maps`` imports ``panav.maps.metric`` only then.
"""
from __future__ import annotations

import importlib
import sys
from typing import Callable


class _Deferred:
    """Stands for a module until its first attribute is read; then every read goes to the real module."""

    def __init__(self, name: str):
        self.__dict__["_name"] = name

    def __getattr__(self, attr: str):
        return getattr(importlib.import_module(self.__dict__["_name"]), attr)

    def __repr__(self) -> str:
        return f"<deferred module {self.__dict__['_name']!r}>"


def lazy_module(name: str):
    """The module ``name``, imported on first attribute access (the module itself when already imported)."""
    return sys.modules.get(name) or _Deferred(name)


def lazy_exports(package: str, exports: dict[str, str]) -> tuple[Callable[[str], object], Callable[[], list[str]]]:
    """``__getattr__`` and ``__dir__`` for ``package`` re-exporting ``exports`` (name -> submodule, e.g. ``".bundle"``).

    A name is imported from its submodule on first use and then kept in the package's namespace.
    """

    def __getattr__(name: str):
        try:
            mod = exports[name]
        except KeyError:
            raise AttributeError(f"module {package!r} has no attribute {name!r}") from None
        value = getattr(importlib.import_module(mod, package), name)
        setattr(sys.modules[package], name, value)
        return value

    def __dir__() -> list[str]:
        return sorted(set(exports) | set(vars(sys.modules[package])))

    return __getattr__, __dir__
