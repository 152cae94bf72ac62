"""A run's recorded surface acceleration against the exact solution of an undamped uniform elastic
layer on a rigid base (free top, laterally tied, vertical P-wave), through the whole run path:
config -> run -> results.h5.

Exact solution (d'Alembert, reflections at the free top and the rigid base):
    a_surface(t) = 2 sum_k (-1)^k a_base(t - (2k + 1) H / V_P),   V_P = sqrt(M / rho),
M the constrained modulus K + 4G/3. Input: a Ricker wavelet of acceleration (its velocity and
displacement return to zero, so no baseline correction), recorded over 20 round trips, through the
default [motion] taper: the record starts at rest, so its own start, within 0.2 s of the pulse, is
not ramped (issue 22 item 6: it was, and the run missed the exact series by 20 % at any mesh).

Tolerance, derived from the dispersion we expect: laterally tied, the mesh is a chain of linear
elements with lumped masses, and with central differences its waves of frequency w travel at
c_h(w) = w h / (2 asin(sin(w dt / 2) / nu)), nu = V_P dt / h (h zone height). The same series with
each frequency delayed by c_h instead of V_P (computed here by FFT) is what the discretisation
alone should give; its NRMSE against the exact series is the expected error (0.92 % at 10 zones,
0.02 % at 40 for this 5 Hz wavelet), and the test allows 1.5 times it plus 0.5 % (1.9 % and 0.5 %).
The run also matches that dispersive series itself within 0.2 % (measured: 0.01 %). A record one
step late, the defect this guards against, gives 3.5 % and 1.1 %: beyond both tolerances.
"""
import numpy as np
import pytest

from fvm.io import results
from fvm.app.run import run

H, RHO, G, NU, F0 = 10.0, 2000.0, 24e6, 0.25, 5.0
K = 2 * G * (1 + NU) / (3 * (1 - 2 * NU))
VP = np.sqrt((K + 4 * G / 3) / RHO)
T0 = 1.2 / F0                      # wavelet centre (s): starts from rest
ROUND_TRIPS = 20


def ricker(t):
    x = (np.pi * F0 * (t - T0)) ** 2
    return (1 - 2 * x) * np.exp(-x)


def exact_surface(t, speed=None):
    """The series at times t; ``speed(w)`` (rad/s -> m/s) applies the discrete dispersion by FFT."""
    n_terms = int(t[-1] * VP / (2 * H)) + 2
    if speed is None:
        return 2 * sum((-1) ** k * ricker(t - (2 * k + 1) * H / VP) for k in range(n_terms))
    dt = t[1] - t[0]
    n = 4 * len(t)
    w = 2 * np.pi * np.fft.rfftfreq(n, dt)
    A = np.fft.rfft(ricker(t[0] + np.arange(n) * dt), n)
    delay = H / speed(np.maximum(w, 1e-9))
    series = 2 * sum((-1) ** k * np.exp(-1j * w * (2 * k + 1) * delay) for k in range(n_terms))
    return np.fft.irfft(A * series, n)[:len(t)]


def run_layer(tmp_path, n_zones):
    duration = T0 + 2 * ROUND_TRIPS * H / VP
    t = np.arange(0.0, duration + 1e-9, 1e-4)
    record = tmp_path / "ricker.txt"
    np.savetxt(record, np.column_stack([t, ricker(t) / 9.80665]))
    cfg = tmp_path / f"layer{n_zones}.toml"
    cfg.write_text(f"""
[run]
engine = "elastic"
output_interval = 1e-6
[mesh]
zones = {n_zones}
zone_size = [1.0, 1.0, {H / n_zones}]
[soil]
density = {RHO}
[material]
shear_modulus = {G}
poisson = {NU}
[motion]
file = "{record}"
units = "g"
baseline = false
direction = "z"
[boundary]
base = "rigid"
lateral = "tied"
[equilibrium]
ratio = 1e-9
""")
    out = run(cfg, tmp_path / f"out{n_zones}")
    data = results.read(out / "results.h5")
    return data["time"], data["nodes/acceleration"][:, -1, 2]


def nrmse(a, b):
    return float(np.sqrt(np.mean((a - b) ** 2)) / np.ptp(b))


@pytest.mark.parametrize("n_zones", [10, 40])
def test_surface_acceleration_matches_exact_layer_solution(tmp_path, n_zones, capsys):
    t, a_top = run_layer(tmp_path, n_zones)
    assert "taper: none at the start (the record starts at rest)" in capsys.readouterr().err   # the run's log
    dt = float(np.median(np.diff(t[1:])))
    h = H / n_zones
    nu = VP * dt / h

    def chain_speed(w):
        s = np.clip(np.sin(w * dt / 2) / nu, 0.0, 1.0)
        return w * h / (2 * np.arcsin(s))

    grid = t[t > 0]
    exact, dispersive = exact_surface(grid), exact_surface(grid, chain_speed)
    tolerance = 1.5 * nrmse(dispersive, exact) + 0.005
    recorded = np.interp(grid, t, a_top)
    assert nrmse(recorded, exact) < tolerance
    assert nrmse(recorded, dispersive) < 0.002
    late = np.interp(grid - dt, t, a_top)   # the same record as if it were one step late
    assert nrmse(late, exact) > tolerance   # the test can tell a one-step offset
