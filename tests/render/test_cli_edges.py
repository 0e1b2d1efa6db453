"""Edges of ``bssrdf-ref render`` (issue 17): an output that cannot be written is refused before
any rendering, and ``mc`` says at once, naming ``--light``, that it renders the collimated disk only."""

import pytest




@pytest.fixture()
def no_render(monkeypatch):
    import bssrdf_ref.render.cli as rc

    def rendered(*a, **k):
        raise AssertionError("the work started before the input was checked")

    monkeypatch.setattr(rc, "_render_one", rendered)


def test_an_output_that_cannot_be_written_is_refused_before_rendering(no_render, run_cli, one_line_error):
    code, out, err = run_cli(["render", "standard-dipole", "--sigma-s", "1", "--sigma-a", "0.1", "--light", "disk:1",
                              "--method", "quadrature", "--pixels", "8", "--output", "/proc/x.png"])
    one_line_error(code, out, err, "--output /proc/x.png")


def test_mc_with_sky_light_is_refused_naming_the_option(tmp_path, no_render, run_cli, one_line_error):
    code, out, err = run_cli(["render", "mc", "--sigma-s", "1", "--sigma-a", "0.1", "--light", "sky:1",
                              "--output", str(tmp_path / "x.png")])
    one_line_error(code, out, err, "--light sky:1")
    assert "collimated disk" in err and "MODEL" in err
