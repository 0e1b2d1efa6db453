"""Each model's total diffuse reflectance against exact half-space values.

At η = 1, g = 0: Chandrasekhar's plane albedo 1 - sqrt(1 - α) H(α, μ0) is exact for all orders,
and (α/2)(1 - μ0 ln((1 + μ0)/μ0)) for the first order, so the multiple-scattering part is exact
too. At any other η >= 1 or g: adding-doubling (:mod:`bssrdf_ref.adding_doubling`, all orders,
converged to 1e-5 relative) and the single-scattering model's closed-form total, which is the
exact first order for any η and g (:mod:`bssrdf_ref.models.single_scattering`); the multiple part
is their difference. A model's total is its closed form where it has one, else its numerical plane
integral.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

from .adding_doubling import total_reflectance
from .integrate import plane_integral
from .medium import Medium
from .models import builtin_model_names, get_model, same_on_halfspace
from .models.exact_halfspace import exact_total
from .numtext import signed

__all__ = ["ExactComparison", "halfspace_names", "model_total", "reference_totals", "compare_with_exact",
           "compare_with_reference", "markdown_table", "markdown_error_matrix"]


@dataclass(frozen=True)
class ExactComparison:
    """One model at one albedo: its total, the exact totals and the relative errors."""

    model: str
    orders: str
    albedo: float
    theta_i: float
    total: float
    exact_all: float
    exact_multiple: float
    exact_single: float

    @property
    def exact_same_orders(self) -> float:
        """The exact value for the orders the model's curve claims to hold."""
        return {"all": self.exact_all, "multiple": self.exact_multiple, "single": self.exact_single}[self.orders]

    @property
    def error_all(self) -> float:
        """Relative error against the all-orders plane albedo."""
        return self.total / self.exact_all - 1.0

    @property
    def error_same_orders(self) -> float:
        """Relative error against the exact value of the model's own orders."""
        return self.total / self.exact_same_orders - 1.0


def halfspace_names() -> list[str]:
    """The built-in models with a half-space curve of their own (the multipole, the standard
    dipole there, left out)."""
    return [n for n in builtin_model_names() if same_on_halfspace(n) is None]


def model_total(name: str, medium: Medium, theta_i: float = 0.0) -> float:
    """A model's total: closed form where it exists, else the plane integral."""
    model = get_model(name)
    return model.total(medium, theta_i) if model.has_total else plane_integral(model, medium, theta_i)


@lru_cache(maxsize=256)
def reference_totals(medium: Medium, theta_i: float = 0.0) -> tuple[float, float, float]:
    """Exact (all orders, single, multiple) totals: Chandrasekhar at η = 1, g = 0, else
    adding-doubling for all orders and the exact first order of the single-scattering model."""
    if medium.eta == 1.0 and medium.g == 0.0:
        return tuple(exact_total(medium, theta_i, o) for o in ("all", "single", "multiple"))
    everything = total_reflectance(medium, theta_i)
    single = get_model("single-scattering").total(medium, theta_i)
    return everything, single, everything - single


def compare_with_reference(name: str, medium: Medium, theta_i: float = 0.0) -> ExactComparison:
    """``name``'s total for ``medium`` at ``theta_i`` against :func:`reference_totals`."""
    exact_all, exact_single, exact_multiple = reference_totals(medium, theta_i)
    return ExactComparison(
        model=name, orders=get_model(name).orders, albedo=medium.albedo, theta_i=theta_i,
        total=model_total(name, medium, theta_i),
        exact_all=exact_all, exact_multiple=exact_multiple, exact_single=exact_single,
    )


def compare_with_exact(name: str, albedo: float, theta_i: float = 0.0) -> ExactComparison:
    """``name``'s total for sigma_t = 1, single-scattering albedo ``albedo``, η = 1, g = 0."""
    return compare_with_reference(name, Medium(sigma_s=albedo, sigma_a=1.0 - albedo), theta_i)


def markdown_table(rows: list[ExactComparison]) -> str:
    """The rows as a Markdown table."""
    out = ["| model | orders | α | θi | model total | exact (all orders) | exact (its orders) | error vs all | error vs its orders |",
           "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        out.append(f"| {r.model} | {r.orders} | {r.albedo:g} | {r.theta_i:g} | {r.total:.5f} | {r.exact_all:.5f} | "
                   f"{r.exact_same_orders:.5f} | {signed(100 * r.error_all, 2)}% | "
                   f"{signed(100 * r.error_same_orders, 2)}% |")
    return "\n".join(out) + "\n"


def markdown_error_matrix(cases: list[tuple[str, Medium]], theta_i: float = 0.0) -> str:
    """One row per labelled medium: η, α, the exact all-orders total, its first-order share, and
    every built-in model's relative error against the all-orders total (%), a model that is another
    on the half-space (:func:`bssrdf_ref.models.same_on_halfspace`) left out."""
    names = halfspace_names()
    out = ["| case | η | α | exact total | first-order share | " + " | ".join(names) + " |",
           "|---|---|---|---|---|" + "---|" * len(names)]
    for label, medium in cases:
        exact_all, exact_single, _ = reference_totals(medium, theta_i)
        errors = [compare_with_reference(n, medium, theta_i).error_all for n in names]
        cells = [f"{medium.eta:g}", f"{medium.albedo:.5f}", f"{exact_all:.5f}",
                 f"{100 * exact_single / exact_all:.1f}%", *(f"{signed(100 * e, 2)}%" for e in errors)]
        out.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(out) + "\n"
