"""profiles: the scene catalogue, the stored reference curves, and the comparison metrics of models
and of curves from files (DESIGN §2).

Examples
--------
>>> import profiles
>>> "paper-sa0p01-t0-eta1" in profiles.scene_names()
True
"""

from bssrdf_ref.lazy import lazy_exports

#: each public name and the submodule it lives in; imported on first use (PEP 562), so that
#: ``import profiles.cli`` does not load the tracer, scipy or the stored references
_HOMES = {
    **{n: "compare" for n in ("Comparison", "compare", "compare_model", "model_bin_averages", "model_curve",
                              "model_total", "reference_order", "compared_range", "has_scene_total")},
    **{n: "catalogue" for n in ("Scene", "regime_of", "scene", "scene_for_medium", "scene_names", "scenes")},
    **{n: "curves" for n in ("Curve", "compare_curve", "read_curve_csv")},
    **{n: "store" for n in ("DATA_DIR", "Reference", "load", "regenerate", "stored", "trace_scene")},
}

__all__ = ["Scene", "scene", "scene_names", "scenes", "scene_for_medium", "regime_of", "Reference", "load",
           "regenerate", "stored", "trace_scene", "DATA_DIR", "Comparison", "compare", "compare_model",
           "model_bin_averages", "model_curve", "model_total", "reference_order", "compared_range", "has_scene_total", "Curve", "read_curve_csv",
           "compare_curve"]


lazy_exports(__name__, _HOMES)
