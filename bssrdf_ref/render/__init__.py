"""Rendering the half-space under a lit disk (issue 9): the scene, the model's own reference
image by quadrature, and the Monte Carlo estimator of Frisvad's slides 3, 19-21; and the sphere
lit by a distant light, by the same two methods (issue 28, :mod:`bssrdf_ref.render.sphere`).

Examples
--------
>>> from bssrdf_ref import Medium
>>> from bssrdf_ref.models import get_model
>>> from bssrdf_ref.render import Frame, Light, exitance_image
>>> img = exitance_image(get_model("standard-dipole"), Medium(1.0, 0.1), Light("disk", 1.0), Frame(2.0, 4))
>>> img.shape
(4, 4)
"""

from ..lazy import lazy_exports

#: each public name and its submodule, imported on first use: the estimator's numba kernels load
#: only when a render runs (``bssrdf_ref.render.cli`` registers the command without them)
_HOMES = {"Progressive": "estimator", "Render": "estimator", "render": "estimator",
          **{n: "quadrature" for n in ("exitance", "exitance_image", "expected_power", "light_total")},
          **{n: "scene" for n in ("Frame", "Light", "parse_light")},
          **{n: "sphere" for n in ("lit_sphere_exitance", "lit_sphere_bin_average", "lit_sphere_estimate")}}

__all__ = ["Light", "Frame", "parse_light", "exitance", "exitance_image", "light_total", "expected_power",
           "Progressive", "Render", "render", "lit_sphere_exitance", "lit_sphere_bin_average", "lit_sphere_estimate"]

lazy_exports(__name__, _HOMES)
