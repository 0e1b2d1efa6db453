"""profiles: the scene catalogue, the stored reference curves, and the comparison metrics of models
and of curves from files (DESIGN §2).

Examples
--------
>>> import profiles
>>> "paper-sa0p01-t0-eta1" in profiles.scene_names()
True
"""

from .compare import Comparison, compare, compare_model, model_bin_averages, model_curve, model_total, reference_order
from .catalogue import Scene, regime_of, scene, scene_for_medium, scene_names, scenes
from .curves import Curve, compare_curve, read_curve_csv
from .store import DATA_DIR, Reference, load, regenerate, stored, trace_scene

__all__ = ["Scene", "scene", "scene_names", "scenes", "scene_for_medium", "regime_of", "Reference", "load", "regenerate", "stored", "trace_scene", "DATA_DIR",
           "Comparison", "compare", "compare_model", "model_bin_averages", "model_curve", "model_total", "reference_order",
           "Curve", "read_curve_csv", "compare_curve"]
