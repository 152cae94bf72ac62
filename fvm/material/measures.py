"""The one place where tension-positive arrays become compression-positive reports.

p' = -tr(s')/3 (Pa, compression positive), q = sqrt(3/2) |dev s'| (Pa, >= 0),
signed triaxial deviator q_axial = s'_rad - s'_ax (positive in compression, with the
axis along z by default), axial strain positive in shortening, volumetric strain
positive in contraction. Lode angle theta in [0, pi/3]: 0 is triaxial compression.
"""
from __future__ import annotations

import numpy as np

IDENTITY = np.eye(3)


def trace(a: np.ndarray) -> np.ndarray:
    return np.einsum("...ii->...", a)


def deviator(a: np.ndarray) -> np.ndarray:
    return a - trace(a)[..., None, None] / 3.0 * IDENTITY


def mean_stress(stress: np.ndarray) -> np.ndarray:
    """p = -tr(stress)/3, compression positive (Pa)."""
    return -trace(stress) / 3.0


def deviatoric_stress(stress: np.ndarray) -> np.ndarray:
    """q = sqrt(3/2 s:s), s = dev(stress) (Pa, >= 0)."""
    s = deviator(stress)
    return np.sqrt(1.5 * np.einsum("...ij,...ij->...", s, s))


def triaxial_deviator(stress: np.ndarray, axis: int = 2) -> np.ndarray:
    """Signed q = sigma_a - sigma_r compression positive: >0 in compression, <0 in extension."""
    radial = [i for i in range(3) if i != axis]
    return -(stress[..., axis, axis] - 0.5 * (stress[..., radial[0], radial[0]] + stress[..., radial[1], radial[1]]))


def lode_angle(stress: np.ndarray) -> np.ndarray:
    """Lode angle (rad) of the compression-positive stress; 0 = triaxial compression, pi/3 = extension."""
    s = -deviator(stress)
    j2 = 0.5 * np.einsum("...ij,...ij->...", s, s)
    j3 = np.linalg.det(s)
    with np.errstate(invalid="ignore", divide="ignore"):
        c = np.where(j2 > 0, 1.5 * np.sqrt(3.0) * j3 / np.maximum(j2, 1e-300) ** 1.5, 1.0)
    return np.arccos(np.clip(c, -1.0, 1.0)) / 3.0


def axial_strain(strain: np.ndarray, axis: int = 2) -> np.ndarray:
    """Axial strain positive in shortening, from a tension-positive strain tensor."""
    return -strain[..., axis, axis]


def volumetric_strain(strain: np.ndarray) -> np.ndarray:
    """Volumetric strain positive in contraction."""
    return -trace(strain)


def shear_strain(strain: np.ndarray, i: int = 0, j: int = 2) -> np.ndarray:
    """Engineering shear strain gamma_ij = 2 eps_ij (sign as in the tensor)."""
    return 2.0 * strain[..., i, j]


def isotropic(p: float | np.ndarray, n: int | None = None) -> np.ndarray:
    """Tension-positive stress array of compression-positive mean stress p (Pa)."""
    p = np.asarray(p, float)
    out = -p[..., None, None] * np.eye(3)
    return out if n is None else np.broadcast_to(out, (n, 3, 3)).copy()


def from_principal(sigma_x, sigma_y, sigma_z) -> np.ndarray:
    """Tension-positive diagonal stress from compression-positive principal values (Pa)."""
    sx, sy, sz = np.broadcast_arrays(*(np.asarray(v, float) for v in (sigma_x, sigma_y, sigma_z)))
    out = np.zeros(sx.shape + (3, 3))
    out[..., 0, 0], out[..., 1, 1], out[..., 2, 2] = -sx, -sy, -sz
    return out


E_MIN, E_MAX = 0.6, 1.0   # Toyoura sand's void-ratio limits: the default of every conversion below


def relative_density(void_ratio, e_min: float = E_MIN, e_max: float = E_MAX):
    return (e_max - np.asarray(void_ratio, float)) / (e_max - e_min)


def void_ratio(relative_density, e_min: float = E_MIN, e_max: float = E_MAX):
    return e_max - np.asarray(relative_density, float) * (e_max - e_min)


def initial_void_ratios(nz: int, relative_density=None, void_ratio=None, e_min: float = E_MIN, e_max: float = E_MAX,
                        who: str = "initialize") -> np.ndarray:
    """[nz] initial void ratios from exactly one of ``relative_density`` (in [0, 1], on ``e_min`` /
    ``e_max``) or ``void_ratio`` (> 0), each a scalar or [nz]; a ValueError naming ``who`` else."""
    if (relative_density is None) == (void_ratio is None):
        raise ValueError(f"{who}: give exactly one of relative_density or void_ratio")
    if relative_density is not None:
        dr = np.broadcast_to(np.asarray(relative_density, float), (nz,)).copy()
        bad = ~np.isfinite(dr) | (dr < 0) | (dr > 1)
        if np.any(bad):
            raise ValueError(f"{who}: relative_density must be in [0, 1], got {dr[bad][0]}")
        return e_max - dr * (e_max - e_min)   # void_ratio(dr, e_min, e_max)
    e = np.broadcast_to(np.asarray(void_ratio, float), (nz,)).copy()
    if np.any(~np.isfinite(e)) or np.any(e <= 0):
        raise ValueError(f"{who}: void_ratio must be > 0, got {e.min()}")
    return e
