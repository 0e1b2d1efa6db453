"""The part every technique's configuration shares (the package docstring, "a validated, frozen
configuration"): its serialisation, so that a new technique writes only its fields, ``resolve``
and ``windows``."""

from __future__ import annotations

from dataclasses import asdict

__all__ = ["Technique"]


class Technique:
    """Base of the frozen configuration dataclasses; ``name`` is the technique's registry key,
    ``geometries`` the geometry kinds (:mod:`bssrdf_ref.geometry`) it serves (its ``resolve`` and
    ``windows`` take the geometry, None: the half-space), and ``geometry_note`` why it serves no
    other."""

    name = ""
    geometries = ("halfspace",)
    geometry_note = "its importance is built for the half-space's one face at z = 0"

    def to_dict(self) -> dict:
        """The configuration as given (``None`` for a default), JSON-safe."""
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict):
        """The configuration from :meth:`to_dict`; ``ValueError`` naming unknown options."""
        unknown = set(d) - set(cls.__dataclass_fields__)
        if unknown:
            raise ValueError(f"{cls.name} options must be among {sorted(cls.__dataclass_fields__)}; "
                             f"got {sorted(unknown)}")
        return cls(**d)
