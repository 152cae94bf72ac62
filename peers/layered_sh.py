"""Vertically propagating SH waves in horizontal linear (visco)elastic layers over an elastic
half-space: the exact frequency-domain solution (Haskell 1953, Thomson 1950; Kramer 1996,
section 7.2.1.5), the independent reference of the layered host column (tests/test_layered_peer.py).

In layer m (top down, thickness h_m, density rho_m, shear-wave speed Vs_m, damping ratio xi_m)
the displacement is u = A_m exp(i(wt + k z)) + B_m exp(i(wt - k z)) with z down from the layer's
top and complex k*_m = w / Vs*_m, Vs*_m = Vs_m sqrt(1 + 2 i xi_m). The free surface gives
A_1 = B_1; continuity of displacement and shear stress at each interface gives

    A_{m+1} = 1/2 A_m (1 + a_m) e^{i k_m h_m} + 1/2 B_m (1 - a_m) e^{-i k_m h_m}
    B_{m+1} = 1/2 A_m (1 - a_m) e^{i k_m h_m} + 1/2 B_m (1 + a_m) e^{-i k_m h_m}

with a_m = rho_m Vs*_m / (rho_{m+1} Vs*_{m+1}) (the half-space is m = n + 1). With A_1 = B_1 = 1
the surface moves 2; the rock's outcrop motion is 2 A_{n+1} (the incident wave doubled at a free
surface), the within motion at the base A_{n+1} + B_{n+1}. Accelerations have the same ratios.
"""
from __future__ import annotations

import numpy as np


def coefficients(freqs, thickness, density, vs, damping=0.0, rock_density=None, rock_vs=None, rock_damping=0.0):
    """(A, B) [n_layers + 1, nf] of the layers (top down; SI units) and the half-space, A_1 = B_1 = 1."""
    w = 2 * np.pi * np.asarray(freqs, float)
    h, rho = np.asarray(thickness, float), np.asarray(density, float)
    xi = np.broadcast_to(np.asarray(damping, float), h.shape)
    v = np.asarray(vs, float) * np.sqrt(1 + 2j * xi)
    rho_all = np.append(rho, rock_density)
    v_all = np.append(v, rock_vs * np.sqrt(1 + 2j * rock_damping))
    A = np.ones((len(h) + 1, w.size), complex)
    B = np.ones((len(h) + 1, w.size), complex)
    for m in range(len(h)):
        a = rho_all[m] * v_all[m] / (rho_all[m + 1] * v_all[m + 1])
        e = np.exp(1j * w / v[m] * h[m])
        A[m + 1] = 0.5 * A[m] * (1 + a) * e + 0.5 * B[m] * (1 - a) / e
        B[m + 1] = 0.5 * A[m] * (1 - a) * e + 0.5 * B[m] * (1 + a) / e
    return A, B


def surface_over_outcrop(freqs, *layers, **rock) -> np.ndarray:
    """Complex transfer function surface / rock outcrop motion (a compliant base's input)."""
    A, _ = coefficients(freqs, *layers, **rock)
    return 1.0 / A[-1]


def surface_over_base(freqs, *layers, **rock) -> np.ndarray:
    """Complex transfer function surface / within motion at the base of the layers (a rigid base's input)."""
    A, B = coefficients(freqs, *layers, **rock)
    return 2.0 / (A[-1] + B[-1])


def resonances(freqs, ratio) -> np.ndarray:
    """Frequencies (Hz) of the local maxima of |ratio| on the grid ``freqs``, refined by a parabola
    through the three samples around each."""
    r = np.abs(np.asarray(ratio))
    i = np.nonzero((r[1:-1] > r[:-2]) & (r[1:-1] >= r[2:]))[0] + 1
    f = np.asarray(freqs, float)
    num = (r[i - 1] - r[i + 1])
    den = 2 * (r[i - 1] - 2 * r[i] + r[i + 1])
    return f[i] + np.where(den != 0, num / np.where(den != 0, den, 1), 0) * (f[i + 1] - f[i])
