"""The host's Darcy flow against an OpenSees u-p column (``quadUP``, peers/opensees_up.py).

Part 1 checks the harness itself: OpenSees' consolidation of the loaded column follows Terzaghi's
series (this pins quadUP's permeability convention, k / gamma_w, and its pore-pressure sign).
Part 2 shakes the same saturated elastic column (10 x 1 m, G 80 MPa, nu 0.3, M 2 GPa, 2 % Rayleigh
at 5 Hz, drained surface) vertically with the paper's record (Loma Prieta, Gilroy Array #1,
component 90, strongest 5 s, 0.8 g) at k = 1e-4 and 1e-2 m/s, and compares the surface
acceleration and the mid-depth excess pore pressure (NRMSE: RMS difference / OpenSees peak).

Tolerances (measured on this machine, NRMSE: acceleration 1.3 % and 0.4 %, pore pressure 1.4 % and
0.9 %, unchanged on 20 zones; peaks 2.3-4.4 % below OpenSees'): NRMSE <= 3 % at k = 1e-4 and <= 2 %
at k = 1e-2, each peak within 8 %. The
remaining difference is not spatial (20 zones give the same numbers): the two codes differ in
mass matrix (lumped vs consistent), pore-pressure location (zone centres vs nodes), time
integration (central difference vs Newmark) and base input (velocity vs acceleration), and
OpenSees' amplitudes are 1-3 % larger; the bounds are about twice the measured values, and five
times below the 16 % NRMSE that separates k = 1e-4 from k = 1e-2 in OpenSees itself, which the
last check asserts (the comparison sees the permeability).
"""

import numpy as np
import pytest

pytest.importorskip("openseespy.opensees", reason="openseespy not installed (pip install openseespy)")

from fvm.core.damping import RayleighDamping  # noqa: E402
from fvm.spec.data import root  # noqa: E402
from peers import opensees_up as up  # noqa: E402
from test_flow import terzaghi_degree  # noqa: E402

RECORD = str(root() / "ground_motions" / "RSN765_LOMAP_G01090.AT2")
RAYLEIGH = RayleighDamping(0.02, 5.0)
TOLERANCE = {1e-4: 0.03, 1e-2: 0.02}


def test_harness_consolidation_follows_terzaghi():
    c = up.UpColumn(n_zones=20, permeability=1e-4)
    targets = np.array([0.05, 0.2, 0.5, 1.0])
    degree = up.consolidation(c, 100e3, targets)
    assert np.abs(degree / terzaghi_degree(targets) - 1).max() < 0.01


@pytest.fixture(scope="module")
def shaken():
    return {k: up.side_by_side(k, RECORD, 0.8, 5.0, RAYLEIGH.ratio, RAYLEIGH.frequency)[1] for k in TOLERANCE}


@pytest.mark.parametrize("k", list(TOLERANCE))
@pytest.mark.parametrize("quantity", ["acceleration", "pore_pressure"])
def test_vertical_shaking_matches_opensees_up(shaken, k, quantity):
    host, peer = shaken[k][quantity]
    assert np.abs(peer).max() > (5.0 if quantity == "acceleration" else 5e4)   # a real response
    assert up.nrmse(peer, host) < TOLERANCE[k]
    assert np.abs(host).max() == pytest.approx(np.abs(peer).max(), rel=0.08)


def test_the_comparison_resolves_the_permeability(shaken):
    for quantity in ("acceleration", "pore_pressure"):
        slow, fast = shaken[1e-4][quantity][1], shaken[1e-2][quantity][1]
        assert up.nrmse(slow, fast) > 5 * TOLERANCE[1e-4]
