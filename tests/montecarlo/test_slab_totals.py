"""The tracer's slab totals against adding-doubling (issue 27, deliverable 3).

Like with like: the tracer's diffuse reflectance R (scattered at least once, out through the top)
and transmittance T (out through the bottom) against :func:`bssrdf_ref.adding_doubling.slab_totals`,
whose R and T exclude the specular reflection and the unscattered beam as the tracer does; the
unscattered parts against their closed form. z = (MC - AD) / sqrt(se_MC² + err_AD²), err_AD the
adding-doubling's own quadrature spread (docs/exact-totals.md, "Slabs"). The media are
:data:`bssrdf_ref.adding_doubling.SLAB_BENCHMARK_MEDIA`: τ = σt T from 0.1 to 32, η = 1, 1.3 and
1.5, g from 0 to 0.9, θi = 0 and 45°.

Default run: six of them at 200,000 photons, |z| < 4 on each of R, T and the unscattered
transmittance (false-failure rate 6.3e-5 per comparison, 1.1e-3 for the 18). Slow run: all 14 at
2,000,000 photons, |z| <= 3 (the issue's bound; 2.7e-3 per comparison, 0.11 over the 42, so the
fixed seeds were checked once and the measured z are printed).
"""

import math

import numpy as np
import pytest

from montecarlo import TallySpec, simulate

iad = pytest.importorskip("iadpython")

from bssrdf_ref.adding_doubling import SLAB_BENCHMARK_MEDIA, slab_totals  # noqa: E402

DEFAULT = [c for c in SLAB_BENCHMARK_MEDIA if c.thickness <= 4.0][:6]


def _z(case, photons, seed):
    exact = slab_totals(case.medium, case.thickness, case.theta_i)
    res = simulate(case.medium, case.theta_i, photons, seed, tallies=TallySpec(), geometry=case.geometry,
                   progress=False)
    en = res.energy()
    out = {}
    parts = [("R", res.total(), exact.R, exact.R_error), ("T", res.total(side="transmit"), exact.T, exact.T_error)]
    if exact.unscattered_T * photons >= 100:  # the unscattered beam where the photons resolve it
        parts.append(("unscattered T", en["unscattered_transmitted"], exact.unscattered_T, 0.0))
    for name, (v, se), want, err in parts:
        out[name] = (v - want) / math.hypot(se, err)
    assert math.isclose(en["specular"][0], exact.specular, rel_tol=1e-12)
    return out


@pytest.mark.parametrize("case", DEFAULT, ids=[c.name for c in DEFAULT])
def test_slab_totals_agree_with_adding_doubling(case):
    z = _z(case, 200_000, 41)
    assert all(abs(v) < 4.0 for v in z.values()), z


@pytest.mark.slow
def test_every_benchmark_slab_within_three_standard_errors():
    zs = {c.name: _z(c, 2_000_000, 43) for c in SLAB_BENCHMARK_MEDIA}
    for name, z in zs.items():
        print(name, " ".join(f"{k} {v:+.2f}" for k, v in z.items()))
    worst = max(abs(v) for z in zs.values() for v in z.values())
    assert len(zs) >= 12 and worst <= 3.0, (worst, zs)
    assert np.isfinite(worst)
