"""The element-test driver against linear elasticity (analytic answers) and its file writers."""
import dataclasses

import numpy as np
import pytest

from fvm.material import measures as ms
from fvm.lab.element_test import ElementTest, read_columns, run, write_csv, write_hdf5
from fvm.material import LinearElastic

E_Y, NU = 80e6, 0.3
K_EL, G_EL = E_Y / (3 * (1 - 2 * NU)), E_Y / (2 * (1 + NU))


def elastic():
    return LinearElastic(K_EL, G_EL)


class NoUndo(LinearElastic):
    """An engine that cannot undo a step (like the DEM REV): restore is forbidden."""
    def restore(self, state):
        raise RuntimeError("this engine cannot restore")


@pytest.mark.parametrize("direction", [1, -1])
def test_drained_triaxial_elastic(direction):
    r = run(NoUndo(K_EL, G_EL), ElementTest(p0=100e3, direction=direction, max_strain=2e-3, strain_increment=1e-5))
    assert abs(r.eps_a[-1]) == pytest.approx(2e-3, rel=1e-6)
    np.testing.assert_allclose(r.eps_v[1:] / r.eps_a[1:], 1 - 2 * NU, rtol=1e-9)
    np.testing.assert_allclose(r.q[1:] / r.eps_a[1:], E_Y, rtol=1e-9)       # q = E eps_a, signed
    np.testing.assert_allclose(r.stress[:, 0, 0], -100e3, rtol=1e-9)        # sigma_3 held
    assert r.servo_error < 1e-9


def test_undrained_biot_elastic():
    M = 3e8
    r = run(elastic(), ElementTest(drainage="biot", biot_modulus=M, p0=100e3, max_strain=2e-3, strain_increment=1e-5))
    Ku = K_EL + M                                   # Gassmann with alpha = 1
    nu_u = (3 * Ku - 2 * G_EL) / (2 * (3 * Ku + G_EL))
    np.testing.assert_allclose(r.eps_v[1:] / r.eps_a[1:], 1 - 2 * nu_u, rtol=1e-8)
    np.testing.assert_allclose(r.pore_pressure, M * r.eps_v, rtol=1e-12, atol=1e-9)  # dp = -M d eps_v
    total_lateral = r.stress[:, 0, 0] - r.pore_pressure
    np.testing.assert_allclose(total_lateral, -100e3, rtol=1e-9)
    assert r.servo_error < 1e-9


def test_undrained_isochoric_elastic():
    r = run(elastic(), ElementTest(drainage="isochoric", max_strain=1e-3, strain_increment=1e-5))
    np.testing.assert_allclose(r.eps_v, 0.0, atol=1e-15)
    np.testing.assert_allclose(r.q, 3 * G_EL * r.eps_a, rtol=1e-9)
    np.testing.assert_allclose(r.p, 100e3, rtol=1e-12)                # no dp' in elastic isochoric
    np.testing.assert_allclose(r.pore_pressure, r.q / 3, rtol=1e-9, atol=1e-9)  # lateral total held


@pytest.mark.parametrize("drainage", ["drained", "isochoric"])
def test_simple_shear_elastic(drainage):
    r = run(elastic(), ElementTest(kind="simple_shear", drainage=drainage, K0=0.5, max_strain=1e-3, strain_increment=1e-5))
    np.testing.assert_allclose(r.tau[1:] / r.gamma[1:], G_EL, rtol=1e-9)   # tau = sigma'_xz = G gamma_xz
    assert r.gamma[-1] == pytest.approx(1e-3, rel=1e-6)
    np.testing.assert_allclose(r.stress[:, 2, 2], r.stress[0, 2, 2], rtol=1e-9)
    np.testing.assert_allclose(r.eps_v, 0.0, atol=1e-12)


def test_k0_start():
    spec = ElementTest(p0=100e3, K0=0.5, max_strain=1e-4, strain_increment=1e-5)
    s0 = spec.initial_stress()[0]
    assert ms.mean_stress(s0) == pytest.approx(100e3)
    assert s0[0, 0] / s0[2, 2] == pytest.approx(0.5)


def test_cyclic_stress_controlled_elastic():
    spec = ElementTest(kind="cyclic_triaxial", drainage="isochoric", p0=100e3, csr=0.1, max_cycles=3,
                       stress_increment=5e-3)
    r = run(NoUndo(K_EL, G_EL), spec)
    amp = 2 * 0.1 * 100e3
    assert r.q.max() == pytest.approx(amp, rel=0.01) and r.q.min() == pytest.approx(-amp, rel=0.01)
    assert r.cycle[-1] == pytest.approx(3.0, abs=0.01)            # stopped at max_cycles
    assert np.abs(r.eps_a).max() == pytest.approx(amp / (3 * G_EL), rel=0.01)
    # reversals: q sign changes 2 per cycle after the first quarter
    s = np.sign(r.q[np.abs(r.q) > 1e-6 * amp])
    crossings = np.sum(s[1:] != s[:-1])
    assert crossings in (5, 6)
    assert r.servo_error < 1e-6


def test_cyclic_biot_elastic():
    """Stress-controlled q with a Biot modulus: eps_a = q / E_u, u = M q / (3 (K + M)) (alpha = 1)."""
    M = 4e8
    r = run(NoUndo(K_EL, G_EL), ElementTest(kind="cyclic_triaxial", drainage="biot", biot_modulus=M, csr=0.1,
                                            max_cycles=2, stress_increment=5e-3))
    Ku = K_EL + M
    Eu = 9 * Ku * G_EL / (3 * Ku + G_EL)
    np.testing.assert_allclose(r.eps_a[1:], r.q[1:] / Eu, rtol=1e-6, atol=1e-12)
    np.testing.assert_allclose(r.pore_pressure, M * r.q / (3 * (K_EL + M)), rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(0.5 * (r.stress[:, 0, 0] + r.stress[:, 1, 1]) - r.pore_pressure, -100e3, rtol=1e-9)
    assert r.servo_error < 1e-6


def test_writers_same_columns(tmp_path):
    r = run(elastic(), ElementTest(max_strain=1e-4, strain_increment=1e-5))
    write_csv(r, tmp_path / "a.csv")
    write_hdf5(r, tmp_path / "a.h5")
    c1, _ = read_columns(tmp_path / "a.csv")
    c2, meta = read_columns(tmp_path / "a.h5")
    assert set(c1) == set(c2)
    for k in c1:
        np.testing.assert_allclose(c1[k], c2[k], rtol=1e-8, atol=1e-12)
    assert meta["engine"] == "LinearElastic"


@pytest.mark.parametrize("kw", [dict(kind="torsion"), dict(drainage="partial"), dict(p0=-1.0),
                                dict(direction=0), dict(kind="cyclic_triaxial", csr=0.0)])
def test_bad_spec(kw):
    with pytest.raises(ValueError):
        ElementTest(**kw)


def test_servo_keeps_the_lateral_modes_apart_whatever_the_blas_kernel(tmp_path):
    """Undrained (Biot) triaxial on P2PSand, sigma_xx and sigma_yy each held: eps_xx stays eps_yy and
    the curve is the same with OpenBLAS's other kernels (issue 12: the servo fed the xx-yy mode back
    into itself, so it grew from a last-bit difference of the 2x2 solve, by 2 % of q on AVX-512)."""
    import os
    import subprocess
    import sys
    child = ("import sys, numpy as np; from fvm.lab import element_test as et; from p2psand import P2PSand\n"
             "r = et.run(P2PSand(), et.ElementTest(kind='triaxial', drainage='biot', p0=100e3, max_strain=0.04,"
             " strain_increment=2e-5, biot_modulus=2e8, zone_data={'relative_density': 0.5}))\n"
             "np.savez(sys.argv[1], q=r.q, strain=r.strain)")
    curves = {}
    for kernel in ("", "Haswell", "Prescott"):   # the one OpenBLAS picks here, AVX2, generic x86-64
        path = tmp_path / f"{kernel or 'default'}.npz"
        env = {**os.environ, "OPENBLAS_CORETYPE": kernel} if kernel else dict(os.environ)
        subprocess.run([sys.executable, "-c", child, str(path)], env=env, check=True)
        curves[kernel] = np.load(path)
    base = curves[""]
    assert np.max(np.abs(base["strain"][:, 0, 0] - base["strain"][:, 1, 1])) < 1e-12
    for kernel in ("Haswell", "Prescott"):
        assert np.max(np.abs(curves[kernel]["q"] - base["q"])) < 1e-8 * np.max(base["q"]), kernel


class StiffensAtPhaseTransformation(NoUndo):
    """Shear modulus 1 % of G_EL below |q| = 0.9 amp, G_EL above (a specimen that flows, then
    dilates), while ``moduli()`` reports the elastic G_EL, as a DEM REV reports its affine moduli:
    the servo's learnt secant is far too soft at the moment the response stiffens."""
    def __init__(self, amp):
        super().__init__(K_EL, G_EL)
        self.amp = amp

    def step(self, strain_rate, dt, spin=None):
        q = float(ms.triaxial_deviator(self.stress)[0])
        self._G[:] = G_EL * (0.01 if abs(q) < 0.9 * self.amp else 1.0)
        return super().step(strain_rate, dt, spin)

    def moduli(self):
        return self._K.copy(), np.full_like(self._G, G_EL)


def test_cyclic_q_does_not_overshoot_its_amplitude_when_the_response_stiffens():
    """Issue 14: q overshot its target by 25-30 % of the amplitude around reversals (DEM REVs)."""
    amp = 2 * 0.15 * 100e3
    r = run(StiffensAtPhaseTransformation(amp), ElementTest(kind="cyclic_triaxial", drainage="isochoric",
                                                            p0=100e3, csr=0.15, max_cycles=4, strain_cap=5e-4))
    assert np.abs(r.q).max() > amp * 0.99          # the limits are reached
    assert r.overshoot < 0.05
    assert np.abs(r.q).max() < 1.05 * amp


class Lags(NoUndo):
    """Half of each step's deviatoric response relaxes in the next step, as the stress a wall REV
    reads does (its wall layer answers at once, the packing behind follows: measured 271 MPa in the
    step, 124 MPa after one more, N 300, 60 kPa); ``moduli()`` reports the immediate stiffness."""
    def __init__(self):
        super().__init__(K_EL, G_EL)
        self.relax = np.zeros((1, 3, 3))

    def step(self, strain_rate, dt, spin=None):
        before = self.stress.copy()
        out = super().step(strain_rate, dt, spin) - self.relax
        self.stress[:] = out
        inc = out - before + self.relax
        self.relax = 0.5 * (inc - np.trace(inc, axis1=1, axis2=2)[:, None, None] / 3 * np.eye(3))
        return out


def test_cyclic_servo_does_not_ring_when_the_response_lags_its_strain():
    """Issue 14: with walls the REV's q overshot by 46-55 % of the amplitude and missed its target
    by 0.19-0.26 p'0: a small step after a large one saw a secant near zero (the relaxation of the
    last), and the next step jumped by the strain cap."""
    amp = 2 * 0.163 * 60e3
    r = run(Lags(), ElementTest(kind="cyclic_triaxial", drainage="isochoric", p0=60e3, csr=0.163, max_cycles=3,
                                strain_cap=5e-5))
    assert r.cycle[-1] >= 3 and np.abs(r.q).max() > 0.99 * amp
    assert r.overshoot < 0.05
    assert r.servo_error < 0.1 * amp / 60e3


def test_the_lag_servo_inverts_a_lagged_response():
    """The lag servo fits ds = 2 G0 de + 2 G1 de_prev and subtracts the response still to come: on
    the same lagging material its q follows the target seven times closer than the plain servo
    (measured 0.007 against 0.048 amp), with no step-to-step jitter (RMS second difference of q
    0.0055 amp against 0.041)."""
    amp = 2 * 0.163 * 60e3
    spec = ElementTest(kind="cyclic_triaxial", drainage="isochoric", p0=60e3, csr=0.163, max_cycles=3, strain_cap=5e-5)
    jitter = {}
    for lag in (False, True):
        r = run(Lags(), dataclasses.replace(spec, lag_servo=lag))
        assert r.cycle[-1] >= 3 and np.abs(r.q).max() > 0.99 * amp and r.overshoot < 0.05
        jitter[lag] = (r.servo_error * 60e3 / amp, float(np.sqrt(np.mean((np.diff(r.q, 2) / amp) ** 2))))
    assert jitter[True][0] < 0.015 and jitter[True][1] < 0.01, jitter
    assert jitter[True][0] < 0.3 * jitter[False][0] and jitter[True][1] < 0.3 * jitter[False][1], jitter


@pytest.mark.parametrize("kind, drainage", [("hold", "isochoric"), ("hold", "biot"), ("creep", "biot"),
                                            ("creep", "drained")])
def test_hold_keeps_an_elastic_state(kind, drainage):
    spec = ElementTest(kind=kind, drainage=drainage, p0=60e3, K0=0.5, max_steps=50)
    r = run(NoUndo(K_EL, G_EL), spec)
    assert len(r.q) == 51
    np.testing.assert_allclose(r.stress, np.broadcast_to(spec.initial_stress(), r.stress.shape), atol=1e-6)
