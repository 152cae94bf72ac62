"""YADE REVs against P2PSand on the same element paths (issue 5 regression): drained triaxial
compression at 100 kPa, dense and loose, to 50 % axial strain. Both engines must agree on the sign
of the volume change at the end and, within 3 degrees, on the critical friction angle: the one
mobilised over eps_a 30-50 %, where both must be near critical state (|d eps_v / d eps_a| < 0.1;
at 20-30 % P2PSand's dense sand still dilates at -0.22, 35.4 deg against 32.2 at critical). And undrained (isochoric)
compression from the K0 state of the default column's middle zone: at Dr 0.6 both are dilative
(no flow liquefaction), with the REV's Dr taken on its own void-ratio limits (the default DEM
column's e_min / e_max)."""
import math

import numpy as np
import pytest

from conftest import REPO
from fvm.spec import config
from fvm.lab import element_test as et
from p2psand import P2PSand
from rev_yade import Pool, testing
from rev_yade.config import RevConfig
from rev_yade.engine import initial_void_ratio
from rev_yade.dem.packing import load_or_prepare

pytestmark = [pytest.mark.yade, pytest.mark.slow]
END_STRAIN, INCREMENT, CRITICAL_FROM = 0.50, 4e-4, 0.30


def critical_friction_angle(r):
    """(friction angle in deg, dilatancy rate d eps_v / d eps_a) over eps_a > CRITICAL_FROM."""
    late = r.eps_a > CRITICAL_FROM
    eta = float(np.mean(r.q[late] / r.p[late]))
    return math.degrees(math.asin(3 * eta / (6 + eta))), float(np.polyfit(r.eps_a[late], r.eps_v[late], 1)[0])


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
    (phi_dem, dil_dem), (phi_p2p, dil_p2p) = critical_friction_angle(dem), critical_friction_angle(p2p)
    assert abs(dil_dem) < 0.1 and abs(dil_p2p) < 0.1
    assert abs(phi_dem - phi_p2p) < 3.0


def test_rev_and_p2psand_dilate_undrained_from_k0_at_dr60():
    """sigma'_z 41.9 kPa, K0 0.5 (the default column at 4.5 m depth), isochoric compression to 1 %:
    p' must rise above p'0 and never fall below 0.9 p'0 in either engine (the REV at Toyoura's
    e 0.76 instead falls to 0.53 p'0: the at-rest collapse of docs/rev_yade.md)."""
    table = config.load(REPO / "configs/column_default_dem.toml").material
    e0 = initial_void_ratio(table)
    sz = 41.9e3
    cfg = RevConfig(n_particles=300, model=1, scale=100.0)
    load_or_prepare(cfg, np.diag([-0.5 * sz, -0.5 * sz, -sz]), e0, 1)
    p0 = 2 * sz / 3
    rate = 1e-3 * math.sqrt(p0 / cfg.density) / cfg.d50      # I ~ 1e-3
    spec = dict(kind="triaxial", drainage="isochoric", p0=p0, K0=0.5, max_strain=0.01, strain_increment=2.5e-5)
    with Pool(cfg, backend="inline", n_workers=1) as pool:
        dem = et.run(pool, et.ElementTest(**spec, dt=2.5e-5 / rate, zone_data={"void_ratio": e0}))
    p2p = et.run(P2PSand(), et.ElementTest(**spec, zone_data={"relative_density": table["relative_density"]}))
    for r in (dem, p2p):
        assert r.p[-1] > p0 and r.p.min() > 0.9 * p0
