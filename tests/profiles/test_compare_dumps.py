"""``compare --csv`` of a binned dump (issue 17, item 3): the bin averages that ``profile mc``
writes are compared bin to bin with the reference's own bins, never averaged over the bins a
second time; a binned dump of other bins is refused saying why; Rd < 0 is refused."""

import numpy as np
import pytest

import profiles
from bssrdf_ref.cli import main
from profiles.curves import compare_curve, read_curve_csv

SCENE = "paper-sa0p01-t0-eta1"


def _dump(path, ref, rd, se, comment=True, x=None, edges=None, strip=None):
    e = ref.x_edges if edges is None else edges
    m, sc = ref.scene.medium, ref.scene
    x = ref.x if x is None else x
    lines = []
    if comment:
        grid = f"{float(e[0])!r}:{float(e[-1])!r}:{e.size - 1}"
        lines.append(f"# profile mc: bin averages, not point values; bins=plane_nee grid={grid} "
                     f"strip_width={ref.strip_width if strip is None else strip!r} points=centres; "
                     f"sigma_s={m.sigma_s!r} sigma_a={m.sigma_a!r} g={m.g!r} eta={m.eta!r} theta_i={sc.theta_i!r}")
    lines.append("x,y,rd,rd_stderr")
    lines += [f"{a!r},0.0,{b!r},{c!r}" for a, b, c in zip(np.asarray(x).tolist(), np.asarray(rd).tolist(),
                                                          np.asarray(se).tolist())]
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.fixture(scope="module")
def ref():
    return profiles.load(SCENE)


@pytest.mark.parametrize("comment", [True, False])
def test_a_dump_of_the_scenes_bins_is_compared_bin_to_bin(ref, tmp_path, comment):
    """A dump of 1.1 x the reference's own bins has a relative error of exactly +10% in every
    compared bin. Averaging it over the bins again (today) moves the bins next to the entry point,
    where Rd is steepest, by several per cent."""
    path = _dump(tmp_path / "d.csv", ref, 1.1 * ref.rd, 0.5 * ref.rd_stderr, comment=comment)
    c, z = compare_curve(read_curve_csv(path), ref)
    used = np.isfinite(c.rel_error)
    assert used.sum() == profiles.compare(ref.rd, ref).bins
    np.testing.assert_allclose(c.rel_error[used], 0.1, rtol=0, atol=1e-12)
    want = 0.1 * ref.rd[used] / np.sqrt((0.5 * ref.rd_stderr[used]) ** 2 + ref.rd_stderr[used] ** 2)
    np.testing.assert_allclose(z[used], want, rtol=1e-12)


def test_the_command_says_it_compared_bin_to_bin(ref, tmp_path, capsys):
    path = _dump(tmp_path / "d.csv", ref, ref.rd, ref.rd_stderr)
    assert main(["compare", "--csv", str(path), "--scene", SCENE]) == 0
    out = capsys.readouterr().out
    assert "bin to bin" in out and "RMS rel. error    0.00%" in out and "Akima" not in out


@pytest.mark.parametrize("change, word", [
    ("edges", "its bins are"),
    ("strip", "its strip width is"),
    ("points", "not the bin centres"),
])
def test_a_binned_dump_of_other_bins_is_refused(ref, tmp_path, capsys, change, word):
    e = ref.x_edges
    kw = {}
    if change == "edges":  # bins of 0.25: twice as many
        kw["edges"] = np.linspace(e[0], e[-1], 2 * e.size - 1)
        kw["x"] = 0.5 * (kw["edges"][1:] + kw["edges"][:-1])
        rd, se = np.repeat(ref.rd, 2), np.repeat(ref.rd_stderr, 2)
    else:
        rd, se = ref.rd, ref.rd_stderr
        if change == "strip":
            kw["strip"] = 1.0
        else:
            kw["x"] = ref.x + 0.1
    path = _dump(tmp_path / "d.csv", ref, rd, se, **kw)
    code = main(["compare", "--csv", str(path), "--scene", SCENE])
    out, err = capsys.readouterr()
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1
    assert "binned dump" in err and "bin to bin" in err and word in err, err


def test_negative_rd_is_refused(tmp_path, capsys):
    x = np.linspace(-17, 17, 341)
    rd = np.exp(-np.abs(x))
    rd[100] = -1e-3
    (tmp_path / "n.csv").write_text("x,y,rd\n" + "".join(f"{a!r},0,{b!r}\n" for a, b in zip(x.tolist(), rd.tolist())))
    code = main(["compare", "--csv", str(tmp_path / "n.csv"), "--scene", SCENE])
    err = capsys.readouterr().err
    assert code == 2 and "rd must be >= 0" in err and "line 102" in err


@pytest.mark.slow
def test_a_fresh_run_of_the_same_medium_agrees_bin_to_bin(tmp_path, capsys):
    """The issue's case: a fresh 200,000-photon run of the scene's medium, dumped by ``profile mc``
    and compared with the stored reference. Independent unbiased runs give z-scores of unit
    variance: over the ~25 bins where both are precise enough (20 at least), RMS z > 1.8 has
    probability below 2e-6 for independent normal z (chi-square with 20 degrees of freedom above
    64.8). Averaged over the bins a second time (before issue 17) this run gave RMS z 2.94 and
    max |z| 10.4, next to the entry point."""
    run = tmp_path / "run.npz"
    assert main(["trace", "--sigma-s", "1", "--sigma-a", "0.01", "--photons", "200000", "--seed", "11",
                 "--estimator", "nee", "--quiet", "--output", str(run)]) == 0
    assert main(["profile", "mc", "--run", str(run), "--output", str(tmp_path / "d.csv")]) == 0
    capsys.readouterr()
    ref = profiles.load(SCENE)
    _, z = compare_curve(read_curve_csv(tmp_path / "d.csv"), ref)
    zu = z[np.isfinite(z)]
    print(f"RMS z-score {np.sqrt(np.mean(zu**2)):.2f} over {zu.size} bins; max |z| {np.max(np.abs(zu)):.2f}")
    assert zu.size >= 20
    rms = float(np.sqrt(np.mean(zu**2)))
    assert rms < 1.8, f"RMS z-score {rms:.2f} over {zu.size} bins"
