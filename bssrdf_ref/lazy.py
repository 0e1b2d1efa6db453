"""Packages whose public names load on first use (PEP 562), so that importing one piece of a
package (its command-line registration, say) does not import all of it.

Examples
--------
>>> import sys, types
>>> pkg = types.ModuleType("demo_pkg")
>>> sys.modules["demo_pkg"] = pkg
>>> lazy_exports("demo_pkg", {"sqrt": "math"}, absolute=True)
>>> pkg.sqrt(9.0)
3.0
"""

from __future__ import annotations

import importlib
import sys
import types

__all__ = ["lazy_exports"]


def lazy_exports(package: str, homes: dict[str, str], absolute: bool = False) -> None:
    """Make each name of ``homes`` an attribute of ``package`` that imports its submodule
    (``homes[name]``, relative to the package unless ``absolute``) the first time it is read.

    A name that is also the name of its own submodule (``montecarlo.simulate``, the function in
    the module of that name) stays the function when the import system binds the submodule to the
    package; the module itself is ``sys.modules[f"{package}.{name}"]``.
    """
    module = sys.modules[package]
    shadowed = {name for name, home in homes.items() if name == home}

    class LazyPackage(types.ModuleType):
        def __getattr__(self, name):
            if name not in homes:
                raise AttributeError(f"module {package!r} has no attribute {name!r}")
            home = homes[name] if absolute else f"{package}.{homes[name]}"
            value = getattr(importlib.import_module(home), name)
            self.__dict__[name] = value
            return value

        def __setattr__(self, name, value):
            if name in shadowed and isinstance(value, types.ModuleType):
                return
            super().__setattr__(name, value)

        def __dir__(self):
            return sorted(set(self.__dict__) | set(homes))

    module.__class__ = LazyPackage
