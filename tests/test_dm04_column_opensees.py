"""The host's DM04 column against OpenSees (issue 23, item 6; peers/opensees_dm04_column.py).

The same column in both codes: ten 1 m zones of saturated Toyoura sand (DM04, the project's
constants), undrained (M = 2 GPa), K0 = 0.5, constant lateral total stress on the four sides, rigid
base shaken vertically by the paper's record (Loma Prieta, Gilroy Array #1, component 90, strongest
0.5 s, 0.8 g), 2 % Rayleigh at 5 Hz; OpenSees with ManzariDafalias in SSPbrick elements and an
undrained pore fluid (one massless bbarBrick per zone with bulk modulus M).

Checked: the geostatic state is the same; on the dense column (e 0.76) the axial strain, p'/p'0 and
the peak strains of the bottom, middle and top zones agree within tolerances set from what the two
codes cannot share (docs/column-peer.md: the elastic floor, each code's own time-step sensitivity);
and two broken hosts fail the same comparison: the Biot coupling off (every depth) and the lateral
total stress applied 5 % low (the middle zone's p'). About 30 s.
"""
import numpy as np
import pytest

pytest.importorskip("openseespy.opensees", reason="openseespy not installed (pip install openseespy)")

import fvm.site.column as column_module  # noqa: E402
from fvm.core.boundary import Pressure  # noqa: E402
from fvm.core.damping import RayleighDamping  # noqa: E402
from fvm.spec.data import root  # noqa: E402
from fvm.site.column import build_model, prepare_motion  # noqa: E402
from p2psand.params import TOYOURA_DM04  # noqa: E402
from peers import opensees_dm04 as od  # noqa: E402
from peers import opensees_dm04_column as oc  # noqa: E402

RECORD = str(root() / "ground_motions" / "RSN765_LOMAP_G01090.AT2")
RAYLEIGH = RayleighDamping(0.02, 5.0)
DENSE = oc.Column(void_ratio=0.76, a0=RAYLEIGH.mass_coefficient, a1=RAYLEIGH.stiffness_coefficient)
# tolerances (docs/column-peer.md): NRMSE of eps_a over the OpenSees peak, of p'/p'0 in units of p'0,
# and the host/OpenSees ratio of max |eps_a|, per zone
TOLERANCE = {"bottom": dict(eps_a=0.2, p=0.06, peak=0.15),
             "middle": dict(eps_a=0.08, p=0.15, peak=0.08),
             "top": dict(eps_a=0.3, p=0.9, peak=0.15)}


def within(metrics: dict) -> dict:
    """{zone: bool} of the comparison's metrics against TOLERANCE."""
    return {z: (m["eps_a_nrmse"] < TOLERANCE[z]["eps_a"] and m["p_nrmse"] < TOLERANCE[z]["p"]
                and abs(m["eps_a_ratio"] - 1) < TOLERANCE[z]["peak"]) for z, m in metrics.items()}


def host_config(c=DENSE):
    return oc.parse_config(oc.host_config(c, RECORD, strongest=0.5))


@pytest.fixture(scope="module")
def peer():
    motion = prepare_motion(host_config())
    return oc.vertical_shaking(DENSE, motion.time, motion.acc, 1e-3)


def test_the_peer_uses_the_project_constants():
    assert oc.PROJECT_DM04 == od.params_from(TOYOURA_DM04)


def test_geostatic_state_is_the_hosts():
    """OpenSees' geostatic p', sigma'_h / sigma'_v and pore pressure against the host's initial state."""
    model = build_model(host_config())
    host_p = -np.trace(model.effective_stress, axis1=1, axis2=2) / 3
    r = oc.geostatic_state(DENSE)
    np.testing.assert_allclose(r.mean_stress[0], host_p, rtol=1e-9)
    np.testing.assert_allclose(r.stress[0, :, 0, 0] / r.stress[0, :, 2, 2], 0.5, rtol=1e-9)
    assert np.all(r.pore_pressure == 0)


def test_dense_column_matches_opensees(peer):
    host = oc.host_column(host_config())
    metrics = oc.compare(host, peer)
    assert all(within(metrics).values()), metrics
    assert metrics["middle"]["eps_a_max"][1] > 5e-3          # a real, plastic response (p' down to 0.2 p'0)
    assert min(m["p_min"][1] for m in metrics.values()) < 0.3


def test_a_broken_biot_coupling_fails_the_comparison(peer):
    """The host's pore pressure held (Biot modulus 0 in the host only): every depth fails. (M itself
    is not resolved: with M 40 to 400 times the skeleton's P-wave modulus the column is nearly
    incompressible, and M / 10 still passes, docs/column-peer.md.)"""
    host = oc.host_column(host_config(oc.Column(void_ratio=0.76, biot_modulus=0.0, a0=DENSE.a0, a1=DENSE.a1)))
    assert not any(within(oc.compare(host, peer)).values())


class LowPressure(Pressure):
    """A broken lateral boundary: the lateral total stress applied 5 % low."""

    def __init__(self, faces, pressure):
        super().__init__(faces, 0.95 * np.asarray(pressure))


def test_a_broken_lateral_boundary_fails_the_comparison(peer, monkeypatch):
    monkeypatch.setattr(column_module, "Pressure", LowPressure)
    host = oc.host_column(host_config())
    assert not all(within(oc.compare(host, peer)).values())
