"""What ``bssrdf-ref models`` lists about each model, without importing the model modules.

A built-in model's module compiles numba kernels and loads scipy when imported (a second or
more); its card (name, label, reference, orders, directional, the geometries it is derived for,
whether it has a closed-form total) is read from the module's source instead: the class of
``MODEL = SomeModel()``, its literal class attributes, and whether it defines ``_total``. Where
the source does not say (an attribute that is computed, a class that inherits from another
model), the module is imported and the model asked. Plug-ins are asked directly (they are
loaded to be listed).

Examples
--------
>>> card = model_card("standard-dipole")
>>> card.name, card.directional, card.orders, card.has_total
('standard-dipole', False, 'multiple', True)
>>> model_card("multipole").geometries
('halfspace', 'slab')
"""

from __future__ import annotations

import ast
from functools import lru_cache
from importlib.util import find_spec
from typing import NamedTuple

__all__ = ["ModelCard", "model_card", "card_of"]

_FIELDS = ("label", "reference", "orders", "directional", "geometries")
_BASES = {"Model", "RadialModel"}  # bases whose defaults are known: Model's class attributes


class ModelCard(NamedTuple):
    """The listing of one model."""

    name: str
    label: str
    reference: str
    orders: str
    directional: bool
    has_total: bool
    geometries: tuple = ("halfspace",)


def card_of(model) -> ModelCard:
    """The card of a loaded model."""
    return ModelCard(model.name, model.label, model.reference, model.orders, bool(model.directional),
                     bool(model.has_total), tuple(model.geometries))


def _class_of_model(tree: ast.Module) -> str | None:
    for node in tree.body:
        if (isinstance(node, ast.Assign) and any(isinstance(t, ast.Name) and t.id == "MODEL" for t in node.targets)
                and isinstance(node.value, ast.Call) and isinstance(node.value.func, ast.Name)
                and not node.value.args and not node.value.keywords):
            return node.value.func.id
    return None


def _card_from_source(name: str, module: str) -> ModelCard | None:
    """The card read from ``module``'s source, or None when the source does not say it all."""
    from .base import Model

    spec = find_spec(module)
    if spec is None or spec.origin is None:
        return None
    with open(spec.origin, encoding="utf-8") as fh:
        tree = ast.parse(fh.read(), spec.origin)
    cls_name = _class_of_model(tree)
    cls = next((n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == cls_name), None)
    if cls is None or not all(isinstance(b, ast.Name) and b.id in _BASES for b in cls.bases):
        return None
    found = {f: getattr(Model, f) for f in _FIELDS}
    found["name"] = None
    has_total = False
    for node in cls.body:
        if isinstance(node, ast.Assign) and len(node.targets) == 1 and isinstance(node.targets[0], ast.Name):
            key = node.targets[0].id
            if key in found:
                try:
                    found[key] = ast.literal_eval(node.value)
                except ValueError:
                    return None
        elif isinstance(node, ast.FunctionDef):
            has_total = has_total or node.name == "_total"
            if node.name == "__init__" and found["name"] is None:
                found["name"] = name  # set in __init__ (Burley's configurations): the registry name
    if found["name"] != name:
        return None
    return ModelCard(name, found["label"], found["reference"], found["orders"], bool(found["directional"]), has_total,
                     tuple(found["geometries"]))


@lru_cache(maxsize=None)
def _builtin_card(name: str, module: str) -> ModelCard | None:
    return _card_from_source(name, module)


def model_card(name: str) -> ModelCard:
    """The card of the registered model ``name``; ``ValueError`` for an unknown name."""
    from . import _REGISTRY, _key, get_model

    key = _key(name)
    if key in _REGISTRY:
        card = _builtin_card(key, f"{__package__}.{_REGISTRY[key]}")
        if card is not None:
            return card
    return card_of(get_model(name))
