"""Analytic BSSRDF models, one module each, registered by name (DESIGN §2-3).

The built-in models are the modules of this package. Another installed package adds a model
through the entry-point group :data:`ENTRY_POINT_GROUP` (``bssrdf_ref.models``): the entry
point's name is the model's name, its object a :class:`Model` instance or a :class:`Model`
subclass (instantiated without arguments). Such a plug-in is then listed, profiled, compared
and reported like a built-in model. A plug-in that fails to load, is not a :class:`Model`, or
whose name is taken (by a built-in model or an earlier plug-in) is left out with one
:class:`PluginWarning` naming its package; a built-in model is never shadowed.

Examples
--------
>>> from bssrdf_ref import Medium, models
>>> m = models.get_model("standard-dipole")
>>> float(m.rd(Medium(1.0, 0.01), 1.0)) > 0
True
"""

from __future__ import annotations

import warnings
from functools import lru_cache
from importlib import import_module

from ..plugins import group_entry_points, package_of
from .base import DomainWarning, Model, RadialModel

__all__ = ["Model", "RadialModel", "DomainWarning", "PluginWarning", "ENTRY_POINT_GROUP", "get_model",
           "model_names", "builtin_model_names", "all_models", "is_plugin", "reload_plugins", "same_on_halfspace"]

ENTRY_POINT_GROUP = "bssrdf_ref.models"

#: registry name -> module under bssrdf_ref.models that defines ``MODEL``. Imported lazily.
_REGISTRY = {
    "standard-dipole": "standard_dipole",
    "better-dipole": "better_dipole",
    "quantized-diffusion": "quantized_diffusion",
    "photon-beam-diffusion": "photon_beam_diffusion",
    "directional-dipole": "directional_dipole",
    "burley": "burley",
    "single-scattering": "single_scattering",
    "multipole": "multipole",
}

#: built-in models whose half-space curve *is* another built-in model's, by construction (the same
#: code): the multipole of a slab is the standard dipole on the half-space. Half-space tables,
#: records and benchmarks list the other model only (:func:`same_on_halfspace`).
_SAME_ON_HALFSPACE = {"multipole": "standard-dipole"}


class PluginWarning(UserWarning):
    """A plug-in model of the ``bssrdf_ref.models`` entry-point group was left out."""


def _key(name) -> str:
    return str(name).strip().lower()


def _instance(obj, name: str) -> Model:
    """The Model an entry point's object stands for; ``TypeError``/``ValueError`` saying why not."""
    if isinstance(obj, type) and issubclass(obj, Model):
        obj = obj()
    if not isinstance(obj, Model):
        raise TypeError(f"its object is a {type(obj).__name__}, not a bssrdf_ref.models.Model instance or subclass")
    if not obj.name:
        obj.name = name
    elif _key(obj.name) != name:
        raise ValueError(f"the model calls itself {obj.name!r}")
    return obj


@lru_cache(maxsize=1)
def _plugins() -> dict[str, Model]:
    """Plug-in models by name, loaded once (each problem warned about once)."""
    out: dict[str, Model] = {}
    owner: dict[str, str] = {}
    for ep in group_entry_points(ENTRY_POINT_GROUP):
        name, pkg = _key(ep.name), package_of(ep)
        where = f"plug-in model {ep.name!r} of package {pkg}"
        if name in _REGISTRY:
            warnings.warn(f"{where} has the name of a built-in model; left out", PluginWarning, stacklevel=2)
            continue
        if name in out:
            warnings.warn(f"{where} has the name of package {owner[name]}'s plug-in model; left out",
                          PluginWarning, stacklevel=2)
            continue
        try:
            out[name] = _instance(ep.load(), name)
        except Exception as exc:  # any failure of a third-party import or constructor: warn and go on
            warnings.warn(f"{where} could not be loaded ({type(exc).__name__}: {exc}); left out", PluginWarning,
                          stacklevel=2)
            continue
        owner[name] = pkg
    return out


def reload_plugins() -> None:
    """Forget the loaded plug-ins: the next look-up reads the entry points again."""
    _plugins.cache_clear()


def builtin_model_names() -> list[str]:
    """Names of the models of this package, in registry order."""
    return list(_REGISTRY)


def model_names() -> list[str]:
    """Names of all registered models: the built-in ones in registry order, then the plug-ins by name."""
    return builtin_model_names() + list(_plugins())


def is_plugin(name: str) -> bool:
    """True when ``name`` is a plug-in model (registered through the entry-point group)."""
    key = _key(name)
    return key not in _REGISTRY and key in _plugins()


def same_on_halfspace(name: str) -> str | None:
    """The registered model whose half-space curve model ``name``'s is, when that is another
    model's by construction (``"multipole"`` -> ``"standard-dipole"``); None otherwise."""
    return _SAME_ON_HALFSPACE.get(_key(name))


def get_model(name: str) -> Model:
    """The model registered as ``name``; ``ValueError`` naming the choices otherwise."""
    key = _key(name)
    if key in _REGISTRY:
        return import_module(f"{__name__}.{_REGISTRY[key]}").MODEL
    plugins = _plugins()
    if key not in plugins:
        raise ValueError(f"model must be one of {', '.join(model_names())}; got {name!r}")
    return plugins[key]


def all_models() -> list[Model]:
    """Every registered model instance, plug-ins included."""
    return [get_model(n) for n in model_names()]
