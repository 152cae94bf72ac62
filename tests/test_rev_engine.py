"""YADE REV: contact law mapping, preparation, homogenisation (Eq. 4), sub-cycling, moduli.

Small model-1 REVs (300 spheres, Toyoura curve x10) from the packing cache (prepared on first use).
"""
import math

import numpy as np
import pytest

from fvm.material import measures
from rev_yade import testing
from rev_yade.config import RevConfig

pytestmark = pytest.mark.yade


def _y():
    from rev_yade.dem import yadeenv
    return yadeenv.load()


def _love_weber_loop(rev):
    """Independent Love-Weber over sphere-sphere contacts: 1/V sum f (x) (x1 - x2 - H d)."""
    y = _y()
    O = y.O
    x0, vol, h = rev.centre_volume()
    walls = set(rev.wall_ids)
    s = np.zeros((3, 3))
    for i in O.interactions:
        if not i.isReal or i.id1 in walls or i.id2 in walls:
            continue
        f = np.array(i.phys.normalForce + i.phys.shearForce)
        l = np.array(O.bodies[i.id1].state.pos) - np.array(O.bodies[i.id2].state.pos)
        if rev.periodic:
            l -= h @ np.array([i.cellDist[k] for k in range(3)], float)
        s += np.outer(f, l)
    return s / vol


def test_two_sphere_contact_matches_pfc_for_equal_radii():
    """kn, ks, kr, rolling cap of a YADE contact vs PFC's linear + rolling-resistance formulas."""
    from rev_yade.dem import scene
    y = _y()
    O = y.O
    cfg = RevConfig()
    for r1, r2 in [(1e-3, 1e-3), (1e-3, 1.5e-3)]:
        O.switchToScene(O.addScene())
        grain, _ = scene.materials(cfg)
        O.materials.append(grain)
        delta = 1e-6
        for x, r in [(0.0, r1), (r1 + r2 - delta, r2)]:
            b = y.utils.sphere((x, 0, 0), r, material=grain)
            b.dynamic = False
            O.bodies.append(b)
        O.engines = scene.engines(cfg)
        O.dt = 1e-9
        O.step()
        i = O.interactions[0, 1]
        rbar = r1 * r2 / (r1 + r2)
        kn_pfc = cfg.e_mod * math.pi * min(r1, r2) ** 2 / (r1 + r2)   # E* A / L
        ks_pfc = kn_pfc / cfg.kn_ks
        fn = np.linalg.norm(np.array(i.phys.normalForce))
        if r1 == r2:
            assert i.phys.kn == pytest.approx(kn_pfc, rel=1e-12)
            assert fn == pytest.approx(kn_pfc * delta, rel=1e-6)
            assert i.phys.ks == pytest.approx(ks_pfc, rel=1e-12)
            assert i.phys.kr == pytest.approx(ks_pfc * rbar ** 2, rel=1e-12)
            assert i.phys.maxRollPl == pytest.approx(cfg.mu_r * rbar, rel=1e-12)
        else:  # documented deviations of YADE's forms from PFC's for unequal radii
            big, small = max(r1, r2), min(r1, r2)
            assert i.phys.kn / kn_pfc == pytest.approx(big / small, rel=1e-12)
            assert i.phys.kr / (i.phys.ks * rbar ** 2) == pytest.approx((r1 + r2) ** 2 / (4 * r1 * r2), rel=1e-12)
            assert i.phys.maxRollPl / (cfg.mu_r * rbar) == pytest.approx(small * (r1 + r2) / (2 * r1 * r2), rel=1e-12)


def test_love_weber_equals_imposed_isotropic_stress():
    rev, _ = testing.packing("periodic", testing.ISO)
    rev.run_steps(200)                     # quasi-static: no imposed motion
    lw = _love_weber_loop(rev)
    np.testing.assert_allclose(lw, _np3(_y().utils.getStress(rev.centre_volume()[1])), rtol=0, atol=1e-9 * 1e5)
    # every packing the preparation accepts held within stress_tol / 2 = 0.5 % through a quiet spell
    # (packing.settle), or says how far it still drifted (settle_error)
    assert np.abs(lw - testing.ISO).max() <= max(0.005, rev.meta["settle_error"]) * 100e3, rev.meta["identity"]


def _np3(m):
    return np.array([[m[i, j] for j in range(3)] for i in range(3)])


def test_prepared_anisotropic_packing_meets_e0_and_stress():
    """Consolidated to (50, 50, 100) kPa: each component within 1 %, e within 0.005 of e0."""
    rev, _ = testing.packing("periodic", testing.K0)
    _, vol, _ = rev.centre_volume()
    vs = sum(4 / 3 * math.pi * _y().O.bodies[int(i)].shape.radius ** 3 for i in rev.sphere_ids)
    assert abs(vol / vs - 1 - testing.TEST_E0) <= 0.005
    lw = _love_weber_loop(rev)
    assert np.abs(lw - testing.K0).max() <= 0.01 * 100e3 * 0.5 + 1e-9   # <= 1 % of the smaller, 50 kPa
    assert rev.meta["mu"] == 0.6 and rev.meta["mu_r"] == 0.38


def _wall_traction(rev):
    """Independent boundary-traction stress of a wall REV: 1/V sum_wall-contacts f_p (x) (x_c - x0)."""
    O = _y().O
    x0, vol, _ = rev.centre_volume()
    s = np.zeros((3, 3))
    for wid in rev.wall_ids:
        for i in O.bodies[wid].intrs():
            if i.isReal:
                f = np.array(i.phys.normalForce + i.phys.shearForce) * (1 if i.id1 == wid else -1)
                s += np.outer(f, np.array(i.geom.contactPoint) - x0)
    return s / vol


def test_eq4_decomposition_identities_wall_rev():
    """contact + boundary + inertial = boundary traction; contact + boundary = YADE's volume-averaged
    particle stress (bodyStressTensors); inertial = 1/V sum m a (x) (x - x0) from the kinematics."""
    y = _y()
    O = y.O
    rev, _ = testing.packing("walls", testing.ISO, e0=testing.WALL_E0)
    rev.newton.damping = 0.0
    grad = 80.0 * np.diag([0.5, 0.5, -1.0])
    for _ in range(3):
        rev.step(grad, 20 * rev.meta["dt_crit"])
    v0 = np.array([tuple(O.bodies[int(i)].state.vel) for i in rev.sphere_ids])
    rev.run_steps(1)
    v1 = np.array([tuple(O.bodies[int(i)].state.vel) for i in rev.sphere_ids])
    t = rev.stress_terms()
    total = t["contact"] + t["boundary"] + t["inertial"]
    scale = np.abs(total).max()
    assert np.abs(total - _wall_traction(rev)).max() <= 1e-10 * scale
    bst = y.utils.bodyStressTensors()
    vp = 4 / 3 * np.pi * rev.radius ** 3
    mean_particle = sum(vp[k] * _np3(bst[int(i)]) for k, i in enumerate(rev.sphere_ids)) / t["volume"]
    np.testing.assert_allclose(0.5 * (mean_particle + mean_particle.T),
                               0.5 * (t["contact"] + t["boundary"] + (t["contact"] + t["boundary"]).T),
                               rtol=0, atol=1e-10 * scale)
    acc = (v1 - v0) / O.dt
    x = rev.positions()
    inertial_kin = np.einsum("p,pi,pj->ij", rev.mass, acc, x - t["centre"]) / t["volume"]
    assert np.abs(inertial_kin - t["inertial"]).max() <= 1e-10 * scale
    assert np.abs(t["inertial"]).max() > 1e-6 * scale   # not trivially zero


def _per_sphere_forces(rev):
    """The pre-issue-16 reading of the force container: one O.forces.f call and three component
    reads per sphere, in sphere_ids order."""
    f = _y().O.forces.f
    out = np.empty((len(rev.sphere_ids), 3))
    for k, i in enumerate(rev.sphere_ids.tolist()):
        v = f(int(i))
        out[k] = [v[0], v[1], v[2]]
    return out


def _per_sphere_positions(rev):
    """Sphere centres read one body at a time, wrapped into the periodic cell (independent of the
    bulk coordsAndDisplacements read)."""
    O = _y().O
    x = np.array([[O.bodies[int(i)].state.pos[k] for k in range(3)] for i in rev.sphere_ids])
    if rev.periodic:
        h = _np3(O.cell.hSize)
        frac = x @ np.linalg.inv(h).T
        x = (frac - np.floor(frac)) @ h.T
    return x


@pytest.mark.parametrize("boundary", ["periodic", "walls"])
def test_bulk_reads_give_the_per_sphere_inertial_term_bit_for_bit(boundary):
    """Issue 16 item 5: Rev.forces / Rev.positions (bulk reads, no per-sphere loop body) equal the
    per-sphere reads bit for bit, and the inertial term from them equals the per-sphere formula
    1/V sum F_p (x) (x_p - x0) bit for bit, on a sheared, compressed REV (walls: wall ids skipped)."""
    rev, _ = testing.packing(boundary, testing.ISO, e0=testing.TEST_E0 if boundary == "periodic" else testing.WALL_E0)
    grad = 60.0 * np.diag([0.5, 0.5, -1.0])
    grad[0, 2] = 15.0
    for _ in range(3):
        rev.step(grad if boundary == "periodic" else np.diag(np.diag(grad)), 20 * rev.meta["dt_crit"])
    f_ref, x_ref = _per_sphere_forces(rev), _per_sphere_positions(rev)
    assert np.abs(f_ref).max() > 0
    np.testing.assert_array_equal(rev.forces(), f_ref)
    np.testing.assert_array_equal(rev.positions(), x_ref)
    t = rev.stress_terms()
    ref = np.einsum("pi,pj->ij", f_ref, x_ref - t["centre"]) / t["volume"]
    np.testing.assert_array_equal(t["inertial"], ref)
    assert np.abs(ref).max() > 0


def _set_update_rotations(on: bool):
    O = _y().O
    il = [e for e in O.engines if type(e).__name__ == "InteractionLoop"][0]
    fs = [f for f in il.geomDispatcher.functors if hasattr(f, "updateRotations")]
    for f in fs:
        f.updateRotations = on
    return fs


@pytest.mark.parametrize("boundary", ["periodic", "walls"])
def test_no_precomputed_rotations_same_forces_and_moments_bit_for_bit(boundary):
    """Issue 16 item 6: Ig2_Sphere_Sphere_ScGeom6D(updateRotations=False), the REV's setting (new
    scenes and loaded ones), gives the same stresses, forces, torques and positions, bit for bit, as
    YADE's default (True) over 300 DEM steps of shear and compression with a reversal: the law's
    incremental form never reads the precomputed twist and bending."""
    from rev_yade.dem import scene
    from rev_yade.dem.scene import Rev
    O = _y().O
    rev0, _ = testing.packing(boundary, testing.ISO, e0=testing.TEST_E0 if boundary == "periodic" else testing.WALL_E0)
    ig2 = [f for e in scene.engines(rev0.cfg) if type(e).__name__ == "InteractionLoop"
           for f in e.geomDispatcher.functors if hasattr(f, "updateRotations")]
    assert ig2 and not any(f.updateRotations for f in ig2)
    data = rev0.to_bytes()
    grad = 40.0 * np.diag([0.5, 0.5, -1.0])
    if boundary == "periodic":
        grad[0, 2] = 10.0
    out = []
    for on in (True, False):
        r = Rev.from_bytes(rev0.cfg, data)
        assert not any(f.updateRotations for f in _set_update_rotations(False))   # as loaded
        _set_update_rotations(on)
        s = [r.step(grad if k % 2 == 0 else -grad, 50 * r.meta["dt_crit"])["stress"] for k in range(6)]
        torques = np.array([tuple(O.forces.t(int(i))) for i in r.sphere_ids])
        out.append((np.array(s), r.forces(), torques, r.positions()))
    for a, b in zip(*out):
        np.testing.assert_array_equal(a, b)
    assert np.abs(out[0][2]).max() > 0   # rolling moments act


def _q_share(boundary, inertial_number, strain=0.03, damping=None, e0=testing.TEST_E0):
    rev, _ = testing.packing(boundary, testing.ISO, e0=e0)
    if damping is not None:
        rev.newton.damping = damping
    p, rho, d = 100e3, rev.cfg.density, rev.meta["d50"]
    rate = inertial_number * math.sqrt(p / rho) / d
    grad = rate * np.diag([0.5, 0.5, -1.0])
    dt = 10 * rev.meta["dt_crit"]
    n = int(strain / (rate * dt))
    qs, qi, ii = [], [], []
    for k in range(n):
        m = rev.step(grad, dt)
        if k >= n // 2:
            qs.append(measures.deviatoric_stress(m["stress"]))
            qi.append(measures.deviatoric_stress(m["stress_inertial"]))
            ii.append(m["inertial_number"])
    return np.mean(qi) / np.mean(qs), np.mean(ii), np.mean(qs)


def test_inertial_term_share_of_q_grows_with_inertial_number():
    # isochoric compression: p' climbs from 100 kPa, so the measured I is below the nominal one
    share_lo, i_lo, _ = _q_share("periodic", 0.15)
    share_hi, i_hi, _ = _q_share("periodic", 0.45)
    assert 0.03 < i_lo < 0.08 and i_hi > 2 * i_lo
    assert share_lo > 0.01
    assert share_hi > share_lo


def _critical_state_q(boundary, seed):
    """Drained triaxial compression of a 1000-sphere REV (e0 0.80, p' 100 kPa, I ~ 3e-3) to 40 %:
    (mean q over eps_a 20-40 %, peak q) in Pa."""
    r = testing.drained_triaxial(boundary, testing.WALL_E0, max_strain=0.40, increment=4e-4,
                                 n_particles=1000, seed=seed)
    return float(np.mean(r.q[r.eps_a > 0.2])), float(r.q.max())


@pytest.mark.slow  # ~25 min on one core, plus six 1000-sphere packings (1-3 min each) on a cold cache
def test_periodic_and_wall_revs_agree_at_critical_state():
    """Same packing specification (N 1000, e0 0.80, 100 kPa, seeds 1-3), slow drained compression:
    the seeds' mean q at critical state within 12 %. (A single 1000-sphere REV still swings by
    +-10 % over 5 % windows of eps_a, hence three seeds and the 20-40 % mean. The bound: a seed's
    q_cs scatters by 4-5 % (sd over seeds, docs/rev_yade.md "Wall vs periodic REVs"), so the
    difference of two three-seed means by ~4 %, and the wall REVs, still dilating at 40 %, come out
    3-6 % higher on every seed: 4.4 % + 2 x 4 %. Measured +4.4 % (cache v11) and +6.7 % (a cold
    cache, 2026-12-18), against the 5 % bound this test had. The peaks differ: flat walls leave
    loose wall layers, so the interior is denser than the periodic REV at the same global e.)"""
    per = [_critical_state_q("periodic", seed) for seed in (1, 2, 3)]
    wall = [_critical_state_q("walls", seed) for seed in (1, 2, 3)]
    q_per, q_wall = np.mean([q for q, _ in per]), np.mean([q for q, _ in wall])
    assert abs(q_wall - q_per) <= 0.12 * q_per, (per, wall)
    assert all(w[1] > p[1] for w, p in zip(wall, per))   # the denser interior shows in the peak


def test_subcycling_keeps_dem_time_equal_to_macro_time():
    rev, _ = testing.packing("periodic", testing.ISO)
    O = _y().O
    dt_macro = 3.5 * rev.meta["dt_crit"]
    t0 = O.time
    m = rev.step(np.zeros((3, 3)), dt_macro)
    assert m["n_sub"] == 4
    assert O.dt == pytest.approx(dt_macro / 4, rel=1e-15)
    assert O.time - t0 == pytest.approx(dt_macro, rel=1e-12)


def test_affine_moduli_bound_the_measured_bulk_modulus():
    rev, _ = testing.packing("periodic", testing.ISO)
    k_aff, g_aff = rev.affine_moduli()
    p0 = measures.mean_stress(rev.measure()["stress"])
    rate, dt = -20.0, 10 * rev.meta["dt_crit"]
    n = 10
    for _ in range(n):
        m = rev.step(rate * np.eye(3), dt)
    k_meas = (measures.mean_stress(m["stress"]) - p0) / (-3 * rate * dt * n)
    assert 0.05 * k_aff < k_meas <= k_aff
    assert g_aff > 0


def test_packing_follows_the_toyoura_curve_by_mass():
    """Mass-weighted D50 = 0.20 mm and Cu = D60/D10 = 1.4 (x scale for model 1), d in 0.10-0.30 mm."""
    rev, _ = testing.packing("periodic", testing.ISO)
    d = np.sort(2 * rev.radius) / rev.cfg.size_factor
    c = np.cumsum(d ** 3) / np.sum(d ** 3)
    d10, d50, d60 = (np.interp(p, c, d) for p in (0.1, 0.5, 0.6))
    assert d50 == pytest.approx(0.20e-3, rel=0.03)
    assert d60 / d10 == pytest.approx(1.4, abs=0.07)
    assert d.min() >= 0.10e-3 * (1 - 1e-9) and d.max() <= 0.30e-3 * (1 + 1e-9)


TOP = (1950.0 - 1000.0) * 9.81 * 0.5          # the default column's top zone: sigma'_v 4.66 kPa, K0 0.5
LOW = np.diag([-0.5 * TOP, -0.5 * TOP, -TOP])  # its packing is the column tests' (tests/test_column_engines.py)


def _low_stress_packing():
    return testing.packing("periodic", LOW, e0=0.76, scale=100.0)


def test_low_stress_k0_packing_meets_e0_and_stress():
    """A few kPa with Toyoura x 100 (the column's top zone): each component within 1 % of the smaller
    (2.33 kPa) by an independent Love-Weber loop, e within 0.005 of 0.76, mu/mu_r restored."""
    rev, _ = _low_stress_packing()
    assert abs(rev.centre_volume()[1] / rev.solid_volume - 1 - 0.76) <= 0.005
    assert np.abs(_love_weber_loop(rev) - LOW).max() <= 0.01 * 0.5 * TOP
    assert rev.meta["mu"] == 0.6 and rev.meta["mu_r"] == 0.38


def test_servo_unloads_and_reports_its_budget():
    """Goal halved: the servo expands the cell to reach it; a too small budget raises naming e reached."""
    rev, _ = _low_stress_packing()
    v0 = rev.centre_volume()[1]
    rev.servo(0.5 * LOW, 0.0025, 40000)
    assert np.abs(rev.servo_stress() - 0.5 * LOW).max() <= 0.0025 * 0.5 * (2 * TOP / 3) + 1e-9
    assert rev.centre_volume()[1] > v0
    with pytest.raises(RuntimeError, match="e reached"):
        rev.servo(2.0 * LOW, 0.0025, 20)


def test_wall_rev_follows_the_imposed_velocity_gradient():
    """Wall faces move with the affine velocity of the imposed L: box sizes grow as prod(1 + D_kk dt)
    and the z walls translate apart in x by L_z * L_xz dt per macro step."""
    O = _y().O
    rev, _ = testing.packing("walls", testing.ISO, e0=testing.WALL_E0)
    grad = np.diag([30.0, 20.0, -60.0])
    grad[0, 2] = 40.0
    dt = 20 * rev.meta["dt_crit"]
    size0 = np.diag(rev.centre_volume()[2]).copy()
    zlo, zhi = rev.wall_ids[4], rev.wall_ids[5]
    shift0 = O.bodies[zhi].state.pos[0] - O.bodies[zlo].state.pos[0]
    expected_shift = 0.0
    for _ in range(5):
        expected_shift += grad[0, 2] * np.diag(rev.centre_volume()[2])[2] * dt
        rev.step(grad, dt)
    size = np.diag(rev.centre_volume()[2])
    np.testing.assert_allclose(size / size0, (1 + np.diag(grad) * dt) ** 5, rtol=1e-9)
    shift = O.bodies[zhi].state.pos[0] - O.bodies[zlo].state.pos[0] - shift0
    assert shift == pytest.approx(expected_shift, rel=1e-9)


def test_wall_moduli_give_the_walls_immediate_stress_response():
    """The wall servo gauges its steps on Rev.wall_moduli, and Rev.moduli (the pool's) bounds them:
    the stress read at the walls per unit
    strain while the packing behind them has had no time to move (one DEM step), which is far
    stiffer than the affine bulk (the servo locked into a two-check limit cycle on the latter at
    N 1000). Measured: a strain increment eps_kk of the box, against a zero-rate run from the same state."""
    rev, _ = testing.packing("walls", testing.ISO, e0=testing.WALL_E0)
    data = rev.to_bytes()
    dt = rev.meta["dt_crit"]
    eps = 1e-6
    moduli = rev.wall_moduli()
    k_aff, g_aff = rev.affine_moduli()
    measured = []
    for k in range(3):
        after = []
        for rate in (eps / dt, 0.0):
            rev.load_bytes(data)
            _y().O.dt = dt
            grad = np.zeros((3, 3))
            grad[k, k] = -rate
            rev.set_velocity_gradient(grad)
            rev.run_steps(1)                 # the walls move ...
            rev.set_velocity_gradient(np.zeros((3, 3)))
            rev.run_steps(1)                 # ... and their contacts answer
            after.append(rev.servo_stress()[k, k])
        measured.append(-(after[0] - after[1]) / eps)
        assert measured[-1] == pytest.approx(moduli[k], rel=0.05)
        assert moduli[k] > 2 * (k_aff + 4 * g_aff / 3)   # 3.3-3.6x here
    rev.load_bytes(data)
    # what the pool reports (host dt, the cyclic driver's step limits) bounds that response too
    k_rep, g_rep = rev.moduli()
    assert k_rep + 4 * g_rep / 3 >= 0.95 * max(measured)   # affine alone: 0.3 x


def test_freshly_prepared_packing_steps_like_its_cached_copy(tmp_path):
    """A cold-cache run must repeat a warm-cache one bit for bit: the prepared REV continues from
    the bytes it cached (a live scene and its reload differ by round-off, which chaos amplifies)."""
    from rev_yade.dem.packing import load_or_prepare
    cfg = testing.test_config(n_particles=100, e_tol=0.2, cache_dir=str(tmp_path), scale=100.0)
    stresses = []
    for expect_loaded in (False, True):
        rev, loaded = load_or_prepare(cfg, testing.ISO, 0.70, 1)
        assert loaded is expect_loaded
        stresses.append([rev.step(np.diag([2.0, 2.0, -4.0]) * (1 + 0.1 * i), 100 * rev.meta["dt_crit"])["stress"]
                         for i in range(10)])
    assert np.array_equal(stresses[0], stresses[1])   # without the reload: 1e-8 relative apart
