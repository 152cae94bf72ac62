"""Bounding-surface sand models implementing fvm.material.Material, vectorised over zones.

``BoundingSurfaceModel`` holds the state and the protocol; ``P2PSand`` and ``DM04`` differ only
in their parameter class (which selects the kernel's state-dependence strategy) and in how the
initial density is given. Stress in and out is tension-positive (Pa); strain rate is the
symmetric velocity gradient (1/s, extension positive).
"""
from __future__ import annotations

import numpy as np

from fvm.material import MaterialBase, check_stress, deviator
from fvm.material.measures import initial_void_ratios, relative_density

from . import kernel
from .params import DM04Parameters, P2PSandParameters

SUBSTEP_STRAIN = 5e-5   # largest strain increment norm of one kernel sub-step (-)
_STATE_KEYS = ("stress", "alpha", "alpha_in", "fabric", "void_ratio", "memory", "half_cycles",
               "fabric_path", "fabric_peak", "z_max", "c_z", "Dr0")
_TENSOR_KEYS = ("stress", "alpha", "alpha_in", "fabric")


class BoundingSurfaceModel(MaterialBase):
    """Shared engine. Subclasses set ``parameter_class``."""

    parameter_class: type = P2PSandParameters

    def __init__(self, params=None, substep_strain: float = SUBSTEP_STRAIN):
        self.params = params if params is not None else self.parameter_class()
        if not isinstance(self.params, self.parameter_class):
            raise ValueError(f"params: expected {self.parameter_class.__name__}, got {type(self.params).__name__}")
        if not substep_strain > 0:
            raise ValueError(f"substep_strain: must be > 0, got {substep_strain}")
        self.substep_strain = float(substep_strain)
        self._P = self.params.vector()
        self.last_stats = np.zeros(3)
        self.nz = 0
        self._moduli = None   # (K, G) of the current state, set by step, cleared by initialize/restore

    # ---- protocol -------------------------------------------------------------------------
    def initialize(self, stress: np.ndarray, relative_density=None, void_ratio=None, **zone_data) -> None:
        """stress[nz,3,3] tension-positive effective stress (Pa); one of relative_density (0..1)
        or void_ratio per zone (scalar or [nz])."""
        stress = check_stress(stress)
        if not np.allclose(stress, np.swapaxes(stress, 1, 2), rtol=0, atol=1e-9 * max(1.0, np.abs(stress).max())):
            raise ValueError("stress: must be symmetric")
        nz = len(stress)
        S = -stress.copy()
        p = np.trace(S, axis1=1, axis2=2) / 3.0
        if np.any(p <= self.params.p_min):
            raise ValueError(f"stress: mean effective stress p' must exceed p_min = {self.params.p_min} Pa, "
                             f"got min {p.min()} Pa")
        e = self._initial_void_ratio(nz, relative_density, void_ratio)
        Dr0 = relative_density_from(e, self.params)
        self.nz = nz
        self._no_spin = np.zeros((nz, 3, 3))
        self.S = S
        r = deviator(S) / (p + self.params.p_r)[:, None, None]   # shifted ratio s / (p' + p_r)
        self.A = r.copy()            # yield surface centred on the initial stress ratio
        self.Ain = r.copy()
        self.Z = np.zeros_like(S)
        self.E = e
        self.Mm = kernel.memory_measures(self._P, self.A)   # memory surface through the initial alpha
        self.ncyc = np.zeros(nz, dtype=np.int64)
        self.Zp = np.zeros(nz)       # accumulated ||dz|| (P2PSand degradation, Itasca eq. 21)
        self.Zk = np.zeros(nz)       # largest ||z|| so far
        self.dr0 = np.ascontiguousarray(Dr0, dtype=float)
        self.zmax, self.cz = self.params.zone_constants(Dr0)
        self.zmax = np.ascontiguousarray(self.zmax, dtype=float)
        self.cz = np.ascontiguousarray(self.cz, dtype=float)
        self._moduli = None

    def _initial_void_ratio(self, nz, Dr, e):
        pr = self.params
        e = initial_void_ratios(nz, Dr, e, pr.e_min, pr.e_max)
        if Dr is None and isinstance(pr, P2PSandParameters):
            Dr = relative_density(e, pr.e_min, pr.e_max)
            if np.any(Dr < 0) or np.any(Dr > 1):
                raise ValueError(f"void_ratio: gives relative density outside [0, 1] with e_min={pr.e_min}, "
                                 f"e_max={pr.e_max}: e in {e.min()}..{e.max()}")
        return e

    def _step(self, strain_rate: np.ndarray, dt: float, spin: np.ndarray | None) -> np.ndarray:
        # Jaumann rotation of every tensor state variable (objectivity), the strain increment, the
        # integration and the moduli at the new state, in one compiled call
        spin = self._no_spin if spin is None else spin
        nz = self.nz
        out = np.empty((nz, 3, 3))
        K = np.empty(nz)
        G = np.empty(nz)
        kernel.step(self._P, self.S, self.A, self.Ain, self.Z, self.E, self.Mm, self.ncyc, self.Zp, self.Zk,
                    self.zmax, self.cz, self.dr0, strain_rate, spin, float(dt), self.substep_strain,
                    self.last_stats, out, K, G)
        self._moduli = (K, G)
        return out

    def moduli(self) -> tuple[np.ndarray, np.ndarray]:
        """Current elastic bulk and shear moduli K, G [nz] (Pa)."""
        if self._moduli is None:
            self._moduli = kernel.moduli(self._P, self.S, self.E, self.dr0, self.Zp, self.Zk)
        K, G = self._moduli
        return K.copy(), G.copy()

    def state(self) -> dict[str, np.ndarray]:
        vals = (-self.S, self.A, self.Ain, self.Z, self.E, self.Mm, self.ncyc, self.Zp, self.Zk, self.zmax, self.cz,
                self.dr0)
        return {k: np.array(v, copy=True) for k, v in zip(_STATE_KEYS, vals)}

    def restore(self, state: dict[str, np.ndarray]) -> None:
        missing = [k for k in _STATE_KEYS if k not in state]
        if missing:
            raise ValueError(f"restore: state lacks {missing}")
        if self.nz and len(state["stress"]) != self.nz:
            raise ValueError(f"restore: state holds {len(state['stress'])} zones, the model {self.nz}")
        nz = len(state["stress"])   # every array one per zone (the kernel reads them unchecked)
        wrong = [k for k in _STATE_KEYS if np.shape(state[k]) != ((nz, 3, 3) if k in _TENSOR_KEYS else (nz,))]
        if wrong:
            raise ValueError(f"restore: state {wrong} not of the shape of {nz} zones ([nz, 3, 3] for "
                             f"{', '.join(_TENSOR_KEYS)}, [nz] for the others)")
        self.S = -np.array(state["stress"], dtype=float)
        self.A, self.Ain, self.Z = (np.array(state[k], dtype=float) for k in ("alpha", "alpha_in", "fabric"))
        self.E, self.Mm = np.array(state["void_ratio"], float), np.array(state["memory"], float)
        self.ncyc = np.array(state["half_cycles"], dtype=np.int64)
        self.Zp, self.Zk = np.array(state["fabric_path"], float), np.array(state["fabric_peak"], float)
        self.zmax, self.cz = np.array(state["z_max"], float), np.array(state["c_z"], float)
        self.dr0 = np.array(state["Dr0"], float)
        self.nz = len(self.S)
        self._no_spin = np.zeros((self.nz, 3, 3))
        self._moduli = None

    def close(self) -> None:
        pass

    # ---- diagnostics ----------------------------------------------------------------------
    def void_ratio(self) -> np.ndarray:
        return self.E.copy()

    def relative_density(self) -> np.ndarray:
        return relative_density_from(self.E, self.params)

    def surfaces(self) -> np.ndarray:
        """[nz, 3]: M^b, M^d (compression values) and Lode factor g of the loading direction."""
        return kernel.surfaces(self._P, self.S, self.A, self.E, self.dr0, self.Zp, self.Zk)

    def degradation(self) -> np.ndarray:
        """[nz]: elastic degradation factor F_d (P2PSand, Itasca eq. 21; 1 in DM04 mode)."""
        return kernel.degradations(self._P, self.Zp, self.Zk, self.dr0)

    def yield_drift(self) -> np.ndarray:
        """f / (p' + p_r) per zone, f = |s - p alpha| - sqrt(2/3) m p with p = p' + p_r (shifted mean
        stress of the plastic equations; 0 on the surface, < 0 inside)."""
        p = np.trace(self.S, axis1=1, axis2=2) / 3.0 + self.params.p_r
        s = deviator(self.S)
        f = np.sqrt(np.einsum("zij,zij->z", s - p[:, None, None] * self.A, s - p[:, None, None] * self.A))
        return f / p - np.sqrt(2.0 / 3.0) * self._P[kernel.I_MYLD]


def relative_density_from(e, params):
    return relative_density(e, params.e_min, params.e_max)


class P2PSand(BoundingSurfaceModel):
    """P2PSand (Cheng & Detournay 2021): Dr-form state dependence. Default = Toyoura."""
    parameter_class = P2PSandParameters


class DM04(BoundingSurfaceModel):
    """Dafalias & Manzari (2004): void-ratio form (psi). Default = their Toyoura set."""
    parameter_class = DM04Parameters
