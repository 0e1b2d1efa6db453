"""How adding-doubling's slab totals move with its quadrature (issue 27, deliverable 3).

For a few slabs (van de Hulst's benchmark α = 0.9, g = 0.75, σt·T = 2 at η = 1, and thin, thick,
η = 1.3 and 1.5, oblique and g = 0.9 variants) the diffuse reflectance R and transmittance T
(specular and unscattered light removed, in closed form) from

* iadpython's own rule, ``Sample(...).rt()`` with 16, 32, 64 and 128 quadrature points (normal
  incidence only: iadpython 0.5.3 does not compute oblique incidence);
* this project's rule (``bssrdf_ref.adding_doubling``: its own nodes and weights, a starting layer
  8 times thinner) at the same fixed sizes;
* ``slab_totals``, converged (three successive sizes agree to 1e-5 relative), with its error.

Fixed-size results are printed as their difference from the converged value. The markdown block
goes into docs/exact-totals.md with ``--write`` (docs/make_exact_totals.py keeps it as measured:
the iadpython columns are round-off of an unstable rule, which no check should hold to a digit).
One BLAS thread: OpenBLAS's threads make these small matrix products 10-100 times slower on a
shared machine.

    .venv/bin/python benchmarks/bench_slab_quadrature.py [--write]
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import iadpython  # noqa: E402
import numpy as np  # noqa: E402
import scipy  # noqa: E402

from bssrdf_ref import Medium  # noqa: E402
from bssrdf_ref import adding_doubling as ad  # noqa: E402

DOCS = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "docs", "exact-totals.md")
BEGIN = "<!-- slab-quadrature: written by benchmarks/bench_slab_quadrature.py --write; kept as measured -->"
END = "<!-- /slab-quadrature -->"
SIZES = (16, 32, 64, 128)
#: (label, albedo, g, eta, optical thickness, theta_i)
CASES = (
    ("van de Hulst", 0.9, 0.75, 1.0, 2.0, 0.0),
    ("thin", 0.9, 0.75, 1.0, 0.1, 0.0),
    ("thick", 0.99, 0.75, 1.0, 32.0, 0.0),
    ("η = 1.3", 0.9, 0.75, 1.3, 2.0, 0.0),
    ("η = 1.5", 0.9, 0.75, 1.5, 2.0, 0.0),
    ("oblique", 0.9, 0.75, 1.5, 2.0, 45.0),
    ("g = 0.9", 0.9, 0.9, 1.5, 2.0, 0.0),
)
FAIL = 0.01  # a fixed-size total more than 1% off (or not a number) is printed as "fails"


def _medium(case) -> Medium:
    _, a, g, eta, _, _ = case
    return Medium(sigma_s=a, sigma_a=1.0 - a, g=g, eta=eta)


def iadpython_rule(case, n: int):
    """(R, T) from iadpython's own quadrature of ``n`` points, or None where it has no answer."""
    _, a, g, eta, tau, theta = case
    if theta != 0.0:
        return None
    with np.errstate(all="ignore"):
        ur1, ut1 = iadpython.Sample(a=a, b=tau, g=g, n=eta, quad_pts=n).rt()[:2]
    spec, unsc_r, unsc_t = ad.unscattered_slab(eta, tau, 1.0)
    return ur1 - spec - unsc_r, ut1 - unsc_t


def module_rule(case, n: int):
    """(R, T) from this project's quadrature of ``n`` points and its starting layer."""
    _, _, _, eta, tau, theta = case
    mu0 = math.cos(math.radians(theta))
    spec, unsc_r, unsc_t = ad.unscattered_slab(eta, tau, mu0)
    ur1, ut1 = ad._slab_collimated(iadpython, _medium(case), tau, mu0, None, n, ad.START_HALVINGS)
    return ur1 - spec - unsc_r, ut1 - unsc_t


def measure():
    """Per case: the converged SlabTotals, its time, and the fixed-size (R, T) of both rules."""
    rows = []
    for case in CASES:
        t0 = time.perf_counter()
        conv = ad.slab_totals(_medium(case), case[4], case[5])
        elapsed = time.perf_counter() - t0
        rows.append((case, conv, elapsed, [iadpython_rule(case, n) for n in SIZES],
                     [module_rule(case, n) for n in SIZES]))
    return rows


def _delta(value, ref: float) -> str:
    if value is None:
        return "n/a"
    if not math.isfinite(value) or abs(value - ref) > FAIL * abs(ref):
        return "fails"
    d = value - ref
    return "< 1e-9" if abs(d) < 1e-9 else f"{d:+.1e}"


def _worst(rows, rule: int, size: int, k: int) -> float:
    """Largest |fixed-size - converged| / converged of a rule (3: iadpython, 4: this one) at ``size``."""
    worst = 0.0
    for row in rows:
        v = row[rule][SIZES.index(size)]
        if v is not None and math.isfinite(v[k]):
            worst = max(worst, abs(v[k] - (row[1].R, row[1].T)[k]) / (row[1].R, row[1].T)[k])
    return worst


def markdown(rows) -> str:
    head = ("| slab | α | g | η | σt·T | θi | total | iadpython 16 | 32 | 64 | 128 | this rule 16 | 32 | 64 | 128 "
            "| converged | error | sizes |\n|" + "---|" * 18 + "\n")
    lines = []
    for case, conv, _, iad_rule, own_rule in rows:
        label, a, g, eta, tau, theta = case
        for k, name in enumerate(("R", "T")):
            ref, err = (conv.R, conv.R_error) if k == 0 else (conv.T, conv.T_error)
            cells = [_delta(None if v is None else v[k], ref) for v in iad_rule + own_rule]
            lines.append(f"| {label} | {a:g} | {g:g} | {eta:g} | {tau:g} | {theta:g} | {name} | " + " | ".join(cells)
                         + f" | {ref:.7f} | {err:.0e} | {conv.sizes[0]}-{conv.sizes[-1]} |")
    vdh = rows[0]
    t_iad = [v[1] + vdh[1].unscattered_T for v in vdh[3]]
    t_conv = vdh[1].T + vdh[1].unscattered_T
    spread16_32 = max(abs(v[k] - (row[1].R, row[1].T)[k]) / (row[1].R, row[1].T)[k]
                      for row in rows if row[3][0] is not None for v in row[3][:2] for k in (0, 1))
    iad64 = max(abs(row[3][2][k] - (row[1].R, row[1].T)[k]) / (row[1].R, row[1].T)[k]
                for row in rows if row[3][2] is not None and row[0][3] != 1.0 for k in (0, 1))
    t32_off = f"{t_iad[1] - t_conv:+.1e}, {abs(t_iad[1] - t_conv) / t_conv:.2%} of Tt"
    worst = [max(_worst(rows, 4, n, k) for k in (0, 1)) for n in SIZES]
    rel_err = max(max(r[1].R_error / r[1].R, r[1].T_error / r[1].T) for r in rows)
    text = f"""{BEGIN}
## Slab totals: how adding-doubling moves with its quadrature

The slab -T < z < 0 (`bssrdf_ref.adding_doubling.slab_totals`): diffuse reflectance R and
transmittance T per unit incident power, the specular reflection and the unscattered light (which
iadpython's UR1 and UT1 include) removed in closed form. Each fixed-size column is that rule's
total minus the converged one ("fails": off by more than 1% or not a number; "n/a": iadpython
0.5.3 does not compute oblique incidence). "this rule" is this project's quadrature (Gauss-Jacobi
nodes, a square-root map above the critical cosine, a node at the refracted beam's cosine) with a
starting layer 8 times thinner than iadpython's; "converged" is `slab_totals` with its error
estimate (spread of the last three sizes plus the starting-layer step).

{head}{chr(10).join(lines)}

What it means:

* On van de Hulst's slab (published Tt = 0.66096, this project {t_conv:.6f}) iadpython's own rule
  gives Tt = {t_iad[0]:.5f} with 16 points and {t_iad[1]:.5f} with 32 ({t32_off}); at 64 and 128 points
  it fails (its Radau weights come from power-series Legendre polynomials, which lose all
  accuracy there; at η ≠ 1 its 64 points are 32 on each side of the critical cosine, up to
  {iad64:.2%} off). Over the normal-incidence slabs above its 16- and 32-point totals are up to
  {spread16_32:.2%} off the converged R or T: an "exact" total taken from it carries that much
  quadrature uncertainty, up to {spread16_32 / 1e-3:.0f} times the 0.1% a photon tracer is held to.
* This project's rule converges: the worst relative difference of R or T from the converged
  value is {worst[0]:.0e} at 16 points, {worst[1]:.0e} at 32, {worst[2]:.0e} at 64 and {worst[3]:.0e} at 128; forward
  scattering (g = 0.9: delta-M keeps n Legendre terms) converges slowest. The converged totals'
  error estimates are at most {rel_err:.0e} relative: against a tracer's 0.1% standard error they
  add nothing a comparison needs to count (added in quadrature they change the combined error by
  under {0.5 * (rel_err / 1e-3) ** 2:.0e}); tests/test_adding_doubling_slab.py checks that each estimate covers
  the difference to a rule of 144-176 points.

Regenerate with `python benchmarks/bench_slab_quadrature.py --write` (measured with iadpython
{iadpython.__version__}, numpy {np.__version__}, scipy {scipy.__version__}).
{END}
"""
    return text


def write_docs(block: str, path: str = DOCS) -> None:
    """Put ``block`` into the page in place of the old one (or at its end)."""
    with open(path, encoding="utf-8") as f:
        page = f.read()
    if BEGIN in page and END in page:
        start, stop = page.index(BEGIN), page.index(END) + len(END) + 1
        page = page[:start] + block + page[stop:]
    else:
        page = page.rstrip("\n") + "\n\n" + block
    with open(path, "w", encoding="utf-8") as f:
        f.write(page)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--write", action="store_true", help="put the table into docs/exact-totals.md")
    args = ap.parse_args(argv)
    rows = measure()
    block = markdown(rows)
    print(block)
    for case, conv, elapsed, _, _ in rows:
        print(f"{case[0]:>14}: slab_totals {elapsed:.2f} s (sizes {conv.sizes})")
    t0 = time.perf_counter()
    ad.slab_benchmark_totals()
    print(f"slab_benchmark_totals ({len(ad.SLAB_BENCHMARK_MEDIA)} slabs): {time.perf_counter() - t0:.2f} s")
    if args.write:
        write_docs(block)
        print(f"wrote {DOCS}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
