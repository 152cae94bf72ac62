"""P2PSand acceptance (issue 3): elasticity, critical state, dilatancy, liquefaction, convergence,
objectivity, state round trip, bad parameters. References: the paper's equations (elastic law,
critical state line A.1, M_ext = c M_comp) and conservation/invariance laws. The formulas of
Itasca's P2PSand page (issue 13): tests/test_p2psand_itasca.py."""
import functools

import numpy as np
import pytest

from fvm.material import measures as ms
from fvm.lab.element_test import ElementTest, run
from fvm.material import Material, deviator
from p2psand import DM04, TOYOURA, P2PSand, P2PSandParameters

P = TOYOURA
M = P.M_comp


def g_formula(Dr, p):
    return P.G0 * (Dr + P.C_Dr) * P.p_atm * (p / P.p_atm) ** P.n


def test_protocol_and_moduli():
    m = P2PSand()
    assert isinstance(m, Material)
    m.initialize(ms.isotropic(np.array([50e3, 200e3])), relative_density=np.array([0.3, 0.8]))
    K, G = m.moduli()
    np.testing.assert_allclose(G, g_formula(np.array([0.3, 0.8]), np.array([50e3, 200e3])), rtol=1e-12)
    np.testing.assert_allclose(K / G, 2 * (1 + P.nu) / (3 * (1 - 2 * P.nu)), rtol=1e-12)


def test_elastic_unloading_shear_modulus():
    """Load plastically, reverse by a tiny shear strain: the response is elastic, G from the formula."""
    m = P2PSand()
    m.initialize(ms.isotropic(100e3, 1), relative_density=0.5)
    D = np.zeros((1, 3, 3))
    D[0, 2, 2], D[0, 0, 0], D[0, 1, 1] = -1e-4, 0.5e-4, 0.5e-4       # isochoric compression
    for _ in range(50):
        s = m.step(D, 1.0)
    Dr, p = m.relative_density()[0], ms.mean_stress(s)[0]
    dE = np.zeros((1, 3, 3))
    dE[0, 0, 1] = dE[0, 1, 0] = -2e-7                                  # small reversed shear
    s2 = m.step(dE, 1.0)
    G = (s2 - s)[0, 0, 1] / (2 * dE[0, 0, 1])
    assert G == pytest.approx(g_formula(Dr, p), rel=5e-3)
    # and a small deviatoric unloading in the triaxial plane
    s3 = m.step(-0.01 * D, 1.0)
    ds, de = deviator(s3 - s2)[0], deviator(-0.01 * D)[0]
    G2 = np.sum(ds * de) / (2 * np.sum(de * de))
    assert G2 == pytest.approx(g_formula(m.relative_density()[0], ms.mean_stress(s2)[0]), rel=5e-3)


def test_state_on_yield_surface_and_restore_bit_exact():
    m = P2PSand()
    m.initialize(ms.isotropic(np.array([60e3, 100e3, 300e3])), relative_density=np.array([0.3, 0.6, 0.9]))
    rng = np.random.default_rng(1)
    for _ in range(200):
        D = rng.normal(size=(3, 3, 3)) * 2e-5
        m.step(D + np.swapaxes(D, 1, 2), 1.0)
        assert np.all(m.yield_drift() <= 1e-8)
    st = m.state()
    path = [rng.normal(size=(3, 3, 3)) * 2e-5 for _ in range(50)]
    a = [m.step(D + np.swapaxes(D, 1, 2), 1.0) for D in path]
    m.restore(st)
    b = [m.step(D + np.swapaxes(D, 1, 2), 1.0) for D in path]
    for x, y in zip(a, b):
        assert np.array_equal(x, y)


def test_zones_are_independent():
    """One batched call equals separate single-zone calls (vectorisation over zones)."""
    Drs, ps = np.array([0.25, 0.7]), np.array([80e3, 150e3])
    D = np.zeros((1, 3, 3))
    D[0, 2, 2], D[0, 0, 1], D[0, 1, 0] = -2e-4, 1e-4, 1e-4
    mb = P2PSand()
    mb.initialize(ms.isotropic(ps), relative_density=Drs)
    singles = [P2PSand() for _ in Drs]
    for s, Dr, p in zip(singles, Drs, ps):
        s.initialize(ms.isotropic(p, 1), relative_density=Dr)
    for _ in range(100):
        sb = mb.step(np.repeat(D, 2, axis=0), 1.0)
        ss = [s.step(D, 1.0)[0] for s in singles]
    np.testing.assert_allclose(sb, np.array(ss), rtol=1e-13, atol=1e-6)


def _triax(Dr, p0, drainage="drained", direction=1, max_strain=0.4, inc=1e-4):
    m = P2PSand()
    r = run(m, ElementTest(drainage=drainage, p0=p0, direction=direction, max_strain=max_strain,
                           strain_increment=inc, zone_data=dict(relative_density=Dr)))
    return m, r


def _eta(r):
    """q / (p' + p_r) at the end: the stress ratio of the plastic equations, whose critical value is
    g M (docs/p2psand.md, low-p' shift); q/p' is larger by (p' + p_r)/p' (1.3 % at 77 kPa)."""
    return r.q[-1] / (r.p[-1] + P.p_r)


@pytest.mark.parametrize("Dr,p0,drainage", [(0.5, 100e3, "drained"), (0.3, 100e3, "drained"),
                                            (0.3, 100e3, "isochoric")])
def test_critical_state_compression(Dr, p0, drainage):
    m, r = _triax(Dr, p0, drainage)
    assert r.eps_a[-1] == pytest.approx(0.4, abs=1e-6)
    assert _eta(r) == pytest.approx(M, rel=0.02)
    assert abs(m.relative_density()[0] - P.critical_relative_density(r.p[-1])) < 0.01
    # the driver's stress error: 1.24e-3 at Dr 0.5 (largest at yield onset); docs/p2psand.md quotes
    # 7e-5..3e-3 for drained triaxial at this increment
    assert r.servo_error < 3e-3


def test_critical_state_extension():
    m, r = _triax(0.3, 100e3, "drained", direction=-1)
    assert -_eta(r) == pytest.approx(P.c * M, rel=0.02)
    assert abs(m.relative_density()[0] - P.critical_relative_density(r.p[-1])) < 0.01


def test_dense_peak_dilation_loose_contraction():
    _, dense = _triax(ms.relative_density(0.668), 400e3, max_strain=0.2)
    eta = dense.q / dense.p
    assert eta.max() > 1.1 * M                      # peak above M_comp
    assert eta.max() > eta[-1] * 1.05               # then softening
    assert dense.eps_v[-1] < -0.02                  # dilation (contraction positive)
    _, loose = _triax(ms.relative_density(0.95), 400e3, max_strain=0.2)
    assert np.all(np.diff(loose.eps_v) >= -1e-12)   # monotonic contraction
    assert loose.eps_v[-1] > 0.005
    assert (loose.q / loose.p).max() < 1.01 * M


def test_convergence_halving_step_peak_q():
    _, a = _triax(0.83, 400e3, max_strain=0.08, inc=1e-4)
    _, b = _triax(0.83, 400e3, max_strain=0.08, inc=5e-5)
    assert b.q.max() == pytest.approx(a.q.max(), rel=5e-3)


def _rotation(angles):
    a, b, c = angles
    Rz = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    Ry = np.array([[np.cos(b), 0, np.sin(b)], [0, 1, 0], [-np.sin(b), 0, np.cos(b)]])
    Rx = np.array([[1, 0, 0], [0, np.cos(c), -np.sin(c)], [0, np.sin(c), np.cos(c)]])
    return Rz @ Ry @ Rx


def test_rotated_loading_gives_rotated_stress():
    Q = _rotation((0.4, -0.7, 1.1))
    s0 = ms.from_principal(60e3, 80e3, 100e3)
    m = P2PSand()
    m.initialize(np.array([s0, Q @ s0 @ Q.T]), relative_density=0.6)
    rng = np.random.default_rng(3)
    for _ in range(300):
        D = rng.normal(size=(3, 3)) * 3e-5
        D = D + D.T
        s = m.step(np.array([D, Q @ D @ Q.T]), 1.0)
        np.testing.assert_allclose(s[1], Q @ s[0] @ Q.T, rtol=0, atol=1e-7 * np.abs(s[0]).max())
        assert np.array_equal(s, np.swapaxes(s, 1, 2)) or np.abs(s - np.swapaxes(s, 1, 2)).max() < 1e-9 * np.abs(s).max()


def test_spin_rotates_stress():
    """Rigid spin only (D = 0): the stress co-rotates (Jaumann), invariants unchanged to O(dt)."""
    m = P2PSand()
    s0 = ms.from_principal(50e3, 50e3, 100e3)
    m.initialize(s0[None], relative_density=0.5)
    w, n = 0.5, 2000
    W = np.zeros((1, 3, 3))
    W[0, 0, 2], W[0, 2, 0] = w, -w
    for _ in range(n):
        s = m.step(np.zeros((1, 3, 3)), 1e-3, spin=W)
    th = w * n * 1e-3
    R = np.array([[np.cos(th), 0, np.sin(th)], [0, 1, 0], [-np.sin(th), 0, np.cos(th)]])
    np.testing.assert_allclose(s[0], R @ s0 @ R.T, atol=2e-3 * 100e3)


def test_pressure_floor_no_nan():
    m = P2PSand()
    m.initialize(ms.isotropic(20e3, 1), relative_density=0.4)
    D = np.eye(3)[None] * 1e-3                            # strong isotropic extension (tension)
    for _ in range(20):
        s = m.step(D, 1.0)
    p = ms.mean_stress(s)
    assert np.all(np.isfinite(s)) and p[0] >= P.p_min * (1 - 1e-12)
    K, G = m.moduli()
    assert np.all(K > 0) and np.all(G > 0)


def test_pressure_shift_keeps_an_elastic_range():
    """Low-p' choice (docs/p2psand.md): the yield surface keeps the size sqrt(2/3) m (p' + p_r) at
    p' -> 0, its centre alpha being the ratio of the shifted stress. (The state index I_p and the
    factor-cut floor of the moduli: tests/test_p2psand_itasca.py.)"""
    p, Dr = 50.0, 0.59
    m = P2PSand()
    m.initialize(ms.isotropic(p, 1), relative_density=Dr)
    G = P.G0 * (Dr + P.C_Dr) * P.p_atm * P.f_cut ** P.n    # moduli at the factor-cut floor
    # elastic range at p' = 50 Pa: q < sqrt(3/2) sqrt(2/3) m (p' + p_r) ~ 14 Pa (without the shift: 0.6 Pa)
    de = 10.0 / (3 * G)                                # isochoric triaxial strain giving q = 10 Pa
    s = m.step(np.diag([0.5 * de, 0.5 * de, -de])[None], 1.0)
    assert ms.triaxial_deviator(s)[0] == pytest.approx(3 * G * de, rel=1e-9)
    assert ms.mean_stress(s)[0] == pytest.approx(p, rel=1e-9)


@pytest.mark.parametrize("kw", [dict(G0=-1.0), dict(nu=0.5), dict(nu=-0.1), dict(phi_comp=0.0),
                                dict(phi_comp=95.0), dict(c=1.2), dict(h0=0.0), dict(lambda_c=-0.1),
                                dict(e_max=0.5), dict(p_atm=0.0), dict(f_cut=-0.1), dict(k_d=-0.2),
                                dict(Fd_min=0.0), dict(m_ratio=0.0)])
def test_bad_parameters(kw):
    with pytest.raises(ValueError, match=list(kw)[0]):
        P2PSandParameters(**kw)


@pytest.mark.parametrize("Dr", [-0.1, 1.2, np.nan])
def test_bad_relative_density(Dr):
    with pytest.raises(ValueError, match="relative_density"):
        P2PSand().initialize(ms.isotropic(100e3, 1), relative_density=Dr)


def test_bad_initial_state():
    with pytest.raises(ValueError, match="stress"):
        P2PSand().initialize(ms.isotropic(-5e3, 1), relative_density=0.5)
    with pytest.raises(ValueError):
        P2PSand().initialize(ms.isotropic(100e3, 1))
    with pytest.raises(ValueError, match="void_ratio"):
        P2PSand().initialize(ms.isotropic(100e3, 1), void_ratio=1.3)
    m = P2PSand()
    m.initialize(ms.isotropic(100e3, 2), relative_density=0.5)
    with pytest.raises(ValueError, match="strain_rate"):
        m.step(np.zeros((3, 3, 3)), 1.0)


def test_dm04_mode_critical_state():
    """DM04 mode (issue 6 preview): undrained compression ends on e_c(p') with q/p' = M."""
    m = DM04()
    r = run(m, ElementTest(drainage="isochoric", p0=100e3, max_strain=0.4, strain_increment=1e-4,
                           zone_data=dict(void_ratio=0.833)))
    assert r.q[-1] / r.p[-1] == pytest.approx(m.params.M, rel=0.02)
    assert m.void_ratio()[0] == pytest.approx(m.params.critical_void_ratio(r.p[-1]), abs=0.005)


CYCLIC = [(0.66, 0.147), (0.59, 0.163)]
# Largest strain step of the stress-controlled driver (as studies/p2psand_acceptance.py): after liquefaction the
# stiffness changes by orders of magnitude within a step, and with the default 2e-3 the secant servo
# over-corrects (0.011 p'0 at p' ~ 1 % p'0). Capped, q lags its target in the soft phase (servo_error
# ~0.18 p'0 is that lag, harmless for a rate-independent model) and never passes +-q_amp.
STRAIN_CAP = 5e-5


@functools.lru_cache(maxsize=None)
def _cyclic(Dr, csr, inc):
    """Undrained cyclic triaxial at p'0 60 kPa to DA 9 % (or 120 cycles), as studies/p2psand_acceptance.py."""
    return run(P2PSand(), ElementTest(kind="cyclic_triaxial", drainage="isochoric", p0=60e3, csr=csr,
                                      target_da=0.09, max_cycles=120, strain_cap=STRAIN_CAP,
                                      stress_increment=inc, zone_data=dict(relative_density=Dr)))


@pytest.mark.slow
@pytest.mark.parametrize("Dr,csr", CYCLIC)
def test_cyclic_liquefaction(Dr, csr):
    r = _cyclic(Dr, csr, 2e-3)
    assert r.p.min() < 0.05 * 60e3 and np.all(np.isfinite(r.p)) and r.p.min() > 0
    assert "N_liquefaction" in r.events and "N_DA_0.09" in r.events
    # butterfly loops: after liquefaction p' keeps dropping below 5 % p'0 (near q = 0) and recovering
    # by dilation to > 15 % p'0 at the q peaks, in several successive half-cycles
    after = r.cycle > r.events["N_liquefaction"]
    low = r.p[after] < 0.05 * 60e3
    assert np.sum(low[1:] & ~low[:-1]) >= 4
    assert r.p[after].max() > 0.15 * 60e3 and r.q[after].max() > 0.95 * 2 * csr * 60e3
    q_amp = 2 * csr * 60e3
    # stress control: never past +-q_amp (by 1.2e-4 q_amp at Dr 0.66 with the degraded moduli of issue 13)
    assert np.abs(r.q).max() <= q_amp * (1 + 3e-4)
    h = _cyclic(Dr, csr, 1e-3)                                     # halving the stress step
    for key in ("N_liquefaction", "N_DA_0.09"):
        assert abs(h.events[key] - r.events[key]) <= 1.0 + 1e-9   # events fall on quarter cycles


@pytest.mark.slow
def test_cyclic_acceptance_issue13():
    """Issue 13's checks on the formulation (not calibration targets): at Dr 0.66 / CSR 0.147 p'
    decreases from cycle to cycle and stays above 5 % p'0 for the first 10 cycles; cycles to DA 9 %
    at Dr 0.66 / CSR 0.147 >= 1.4 x those at Dr 0.59 / CSR 0.163 (laboratory: 37 and 12); both
    within 120 cycles."""
    dense, loose = (_cyclic(Dr, csr, 2e-3) for Dr, csr in CYCLIC)
    ends = [np.interp(k, dense.cycle, dense.p) for k in range(0, 11)]
    assert np.all(np.diff(ends) < 0)
    assert dense.events["N_liquefaction"] >= 10 and min(ends) > 0.05 * 60e3
    n_dense, n_loose = dense.events["N_DA_0.09"], loose.events["N_DA_0.09"]
    assert n_dense >= 1.4 * n_loose and max(n_dense, n_loose) <= 120


@pytest.mark.slow
def test_cyclic_biot_matches_isochoric():
    """With water's Biot modulus (5.5 GPa >> K) the undrained response is isochoric: same N_liq."""
    spec = dict(kind="cyclic_triaxial", p0=60e3, csr=0.163, target_da=0.05, max_cycles=40,
                strain_cap=STRAIN_CAP, zone_data=dict(relative_density=0.59))
    a = run(P2PSand(), ElementTest(drainage="isochoric", **spec))
    b = run(P2PSand(), ElementTest(drainage="biot", **spec))
    assert abs(a.events["N_liquefaction"] - b.events["N_liquefaction"]) <= 0.25
    assert np.abs(b.q).max() <= 2 * 0.163 * 60e3 * (1 + 1e-4) and np.abs(b.eps_v).max() < 1e-4
    assert abs(a.events["N_DA_0.02"] - b.events["N_DA_0.02"]) <= 0.25
