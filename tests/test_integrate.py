"""The plane integral's azimuthal quadrature (bssrdf_ref.integrate): its default resolves the
directional dipole's total at grazing incidence, where the azimuthal shape is sharpest."""

import pytest

import profiles
from bssrdf_ref.integrate import plane_integral
from bssrdf_ref.models import get_model

#: the catalogue's scenes where 128 azimuths differ most from 512 (measured over every scene: 2.4e-6 at most)
GRAZING = ("stress-ap0p3-t80-eta1", "map-ap0p1-t85-eta1", "map-ap0p9-t85-eta1")


@pytest.mark.parametrize("name", GRAZING)
def test_the_default_azimuths_agree_with_four_times_as_many(name):
    sc = profiles.scene(name)
    model = get_model("directional-dipole")
    fine = plane_integral(model, sc.medium, sc.theta_i, azimuth_panels=32)
    assert plane_integral(model, sc.medium, sc.theta_i) == pytest.approx(fine, rel=1e-5, abs=0)
