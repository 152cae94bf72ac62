"""A layered linear-elastic site through the config path ([[layer]], compliant base, S-wave) against
the exact layered SH solution (peers/layered_sh.py: Haskell-Thomson, Kramer 1996 7.2.1.5).

Three layers (top down 6, 8, 10 m; Vs 150, 250, 400 m/s; 1800, 1900, 2000 kg/m3) on rock (Vs 800 m/s,
2200 kg/m3), 0.5 m zones, no damping on either side (the only damping is the radiation through the
Lysmer base, exact in 1-D for the continuum). Input: 4 s of band-limited (0.3-25 Hz) noise in m/s2
then 3 s at rest (the response has decayed through the base by then), as the rock's outcrop motion.

Tolerance, from the discretisation: a tied one-zone column in simple shear is a lumped-mass shear
chain (masses rho h, springs G/h), whose waves travel at c sin(kh/2)/(kh/2): the relative frequency
error is at most eps(f) = (kh)^2/24 = pi^2/6 (f h / Vs)^2 (central differences reduce it by 1 - C^2,
C = Vs dt/h, neglected) in the softest layer (Vs 150 m/s: 20 zones per wavelength at 15 Hz, eps 0.41 %).
So each resonance must lie within eps(f) of the exact one, and |H(f)| within the exact |H| over
[f (1 - eps), f (1 + eps)], widened by the chain's impedance error rho c (1 - (kh)^2/8): 3 eps(f)
relative (it sets the peaks' heights through the impedance contrasts). Compared over 0.5-15 Hz.
"""
import tomllib

import numpy as np
import pytest
from scipy.signal import butter, sosfiltfilt

from fvm.spec import config
from fvm.material.composite import ZoneGroups
from fvm.site.column import attach_base_motion, build_model, prepare_motion
from peers.layered_sh import resonances, surface_over_outcrop

H, VS, RHO = [6.0, 8.0, 10.0], [150.0, 250.0, 400.0], [1800.0, 1900.0, 2000.0]
ROCK = dict(rock_density=2200.0, rock_vs=800.0)
DZ, F_MAX, DT = 0.5, 15.0, 0.001


def eps(f):
    return np.pi ** 2 / 6 * (np.asarray(f) * DZ / min(VS)) ** 2


def site_config(record) -> config.RunConfig:
    layers = "".join(f"[[layer]]\nthickness = {h}\nzone_size = {DZ}\ndensity = {r}\n[layer.material]\n"
                     f"shear_modulus = {r * v * v}\n" for h, v, r in zip(H, VS, RHO))
    text = f"""
[run]
engine = "elastic"
[mesh]
zone_size = [1.0, 1.0, {DZ}]
[material]
poisson = 0.25
{layers}
[motion]
file = "{record}"
units = "m/s2"
direction = "x"
taper = 0.0
baseline = false
[boundary]
base = "compliant"
lateral = "tied"
rock_density = {ROCK['rock_density']}
rock_vs = {ROCK['rock_vs']}
"""
    return config.parse(tomllib.loads(text), text=text)


@pytest.fixture(scope="module")
def host_tf(tmp_path_factory):
    rng = np.random.default_rng(27)
    n = int(4.0 / DT)
    a = sosfiltfilt(butter(4, [0.3, 25.0], "bandpass", fs=1 / DT, output="sos"), rng.standard_normal(n))
    a = np.r_[a * np.hanning(n) ** 0.5, np.zeros(int(3.0 / DT))]
    record = tmp_path_factory.mktemp("peer") / "noise_ms2.txt"
    np.savetxt(record, np.c_[np.arange(a.size) * DT, a], fmt="%.6f %.8e")
    c = site_config(record)
    motion = prepare_motion(c)
    model = build_model(c)
    assert isinstance(model.material, ZoneGroups) and len(model.material.groups) == 3   # a material per layer
    model.solve_equilibrium(c.equilibrium.ratio, c.equilibrium.max_steps)
    attach_base_motion(model, motion, c)
    top = model.mesh.node_sets["zmax"][0]
    t, acc = [], []
    model.run(motion.duration, lambda m: (t.append(m.time - m.dt), acc.append(m.acceleration[top, 0])))
    surface = np.interp(motion.time, t, acc)
    n_fft = 4 * 2 ** int(np.ceil(np.log2(a.size)))
    f = np.fft.rfftfreq(n_fft, DT)
    band = (f > 0.5) & (f < F_MAX)
    return f[band], (np.fft.rfft(surface, n_fft) / np.fft.rfft(motion.acc, n_fft))[band]


def within(f, host, vs=VS):
    """(resonances within eps, |H| within the eps-shifted exact band widened by 3 eps) for a profile."""
    exact = surface_over_outcrop(f, H, RHO, vs, **ROCK)
    p_host, p_exact = resonances(f, host)[:3], resonances(f, exact)[:3]
    peaks = np.abs(p_host / p_exact - 1) <= eps(p_exact)
    shifted = np.abs([surface_over_outcrop(f * (1 + s * eps(f)), H, RHO, vs, **ROCK) for s in np.linspace(-1, 1, 21)])
    lo, hi = shifted.min(0) * (1 - 3 * eps(f)), shifted.max(0) * (1 + 3 * eps(f))
    amplitude = (np.abs(host) >= lo) & (np.abs(host) <= hi)
    return peaks, amplitude, p_host, p_exact


def test_resonances_match_the_exact_layered_solution(host_tf):
    f, host = host_tf
    peaks, _, p_host, p_exact = within(f, host)
    assert p_exact[0] == pytest.approx(3.486, abs=0.01)   # the profile's first mode (exact solution)
    assert peaks.all(), (p_host, p_exact, eps(p_exact))


def test_transfer_function_matches_within_the_discretisation_tolerance(host_tf):
    f, host = host_tf
    _, amplitude, _, _ = within(f, host)
    assert amplitude.all(), f[~amplitude]


def test_a_profile_five_percent_off_fails_the_same_check(host_tf):
    """The check is sharp enough to see a middle layer 5 % stiffer in Vs (2.5 % in travel time)."""
    f, host = host_tf
    peaks, amplitude, _, _ = within(f, host, vs=[150.0, 262.5, 400.0])
    assert not peaks.all() and not amplitude.all()
