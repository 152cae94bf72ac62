"""YADE REVs against P2PSand on the same element paths (issue 5 regression): drained triaxial
compression at 100 kPa, dense and loose, to 30 % axial strain. Both engines must agree on the sign
of the volume change at the end and on the friction angle mobilised over the last 20 % of the test
(both are close to, not yet at, critical state there) within 3 degrees."""
import math

import numpy as np
import pytest

from fvm import element_test as et
from p2psand import P2PSand
from rev_yade import testing

pytestmark = [pytest.mark.yade, pytest.mark.slow]
END_STRAIN, INCREMENT = 0.30, 4e-4


def end_friction_angle(r):
    late = r.eps_a > 0.8 * r.eps_a[-1]
    eta = float(np.mean(r.q[late] / r.p[late]))
    return math.degrees(math.asin(3 * eta / (6 + eta)))


def dem_triaxial(e0):
    return testing.drained_triaxial("periodic", e0, END_STRAIN, INCREMENT)  # I ~ 3e-3: quasi-static


def p2psand_triaxial(e0):
    spec = et.ElementTest(kind="triaxial", drainage="drained", p0=100e3, max_strain=END_STRAIN,
                          strain_increment=INCREMENT, zone_data={"void_ratio": e0})
    return et.run(P2PSand(), spec, engine="p2psand")


@pytest.mark.parametrize("e0", [0.62, testing.WALL_E0], ids=["dense", "loose"])
def test_rev_and_p2psand_agree_on_dilatancy_sign_and_friction(e0):
    dem, p2p = dem_triaxial(e0), p2psand_triaxial(e0)
    assert np.sign(dem.eps_v[-1]) == np.sign(p2p.eps_v[-1])
    assert abs(end_friction_angle(dem) - end_friction_angle(p2p)) < 3.0
