"""Configuration of a YADE REV: grains, contact law, preparation, boundary, numerics.

Units SI. ``e0``, the initial stress and the seed come per zone through ``Pool.initialize``.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
from pathlib import Path

import numpy as np

from . import psd

# bump when preparation changes what a packing is (per boundary kind: 11 = wall servo gauged on the
# wall contacts, periodic packings unchanged; 12 = compaction recipe in the key, PackingFlows check)
CACHE_VERSION = {"periodic": 12, "walls": 12}
ROLLING = ("scaled", "zero", "full")   # named rolling frictions while compacting (packing.compact)
COMPACTION_FLOOR = 30e3   # Pa: default lowest compaction mean stress (packing.prepare)


@dataclasses.dataclass(frozen=True)
class RevConfig:
    n_particles: int = 7000
    model: int = 2                  # 2: Toyoura curve as is; 1: diameters times `scale`
    scale: float = 10.0             # model-1 size factor (ignored for model 2)
    size_curve: str = "toyoura"
    density: float = 2600.0         # grain density (kg/m3)
    e_mod: float = 400e6            # PFC effective modulus E* (Pa), see docs/rev_yade.md
    kn_ks: float = 3.0
    mu: float = 0.6                 # sliding friction coefficient
    mu_r: float = 0.38              # PFC rolling friction coefficient
    damping: float = 0.6            # Cundall local damping in the REV (0 allowed)
    boundary: str = "periodic"      # 'periodic' or 'walls'
    seed: int = 1
    e_tol: float = 0.005            # |e - e0| after compaction
    stress_tol: float = 0.01        # relative error on each principal stress after consolidation
    dt_safety: float = 1.0          # dt_dem <= dt_safety * PWaveTimeStep (0.36 of the stiffness limit)
    prep_strain_step: float = 2e-5  # max strain per DEM step while compacting
    compaction: str = "k0"          # under the goal's stress ratio, or 'isotropic' (packing.compact)
    compaction_rolling: str = "scaled"  # rolling friction while compacting: mu_r mu_c/mu, 'zero', 'full' (mu_r) or a number
    preshear: int = 0               # drained unload-reload cycles goal -> isotropic (same p) -> goal after consolidation
    compaction_floor: float = COMPACTION_FLOOR  # Pa: compaction at max(p_goal, floor); 0: every packing at its own stress
    prep_max_steps: int | None = None  # per servo stage; None: 60000 (N/300)^(1/3)
    cache_dir: str | None = None    # default $GEOMS_CACHE or ~/.cache/geomultiscale/packings

    def __post_init__(self):
        if self.compaction_rolling not in ROLLING and _nonnegative(self.compaction_rolling):
            object.__setattr__(self, "compaction_rolling", repr(float(self.compaction_rolling)))   # one key
        checks = [
            ("n_particles", self.n_particles >= 2), ("model", self.model in (1, 2)),
            ("scale", self.scale > 0), ("density", self.density > 0), ("e_mod", self.e_mod > 0),
            ("kn_ks", self.kn_ks > 0), ("mu", self.mu >= 0), ("mu_r", self.mu_r >= 0),
            ("damping", 0 <= self.damping < 1), ("boundary", self.boundary in ("periodic", "walls")),
            ("e_tol", self.e_tol > 0), ("stress_tol", self.stress_tol > 0),
            ("dt_safety", 0 < self.dt_safety <= 1), ("prep_strain_step", self.prep_strain_step > 0),
            ("prep_max_steps", self.prep_max_steps is None or self.prep_max_steps > 0),
            ("compaction", self.compaction in ("isotropic", "k0")),
            ("compaction_rolling", self.compaction_rolling in ROLLING or _nonnegative(self.compaction_rolling)),
            ("preshear", self.preshear >= 0),
            ("compaction_floor", self.compaction_floor >= 0),
        ]
        for name, ok in checks:
            if not ok:
                raise ValueError(f"RevConfig: bad {name} = {getattr(self, name)!r}")
        psd.curve(self.size_curve)

    @property
    def size_factor(self) -> float:
        return self.scale if self.model == 1 else 1.0

    def psd(self):
        return psd.curve(self.size_curve, self.size_factor)

    @property
    def d50(self) -> float:
        return psd.diameter_at(0.5, self.size_curve, self.size_factor)

    def cache_path(self) -> Path:
        d = self.cache_dir or os.environ.get("GEOMS_CACHE") or Path.home() / ".cache/geomultiscale/packings"
        return Path(d)

    @staticmethod
    def library_path() -> Path:
        """The packings shipped with the code, read-only (``<key>.scene.gz``): ``packings/`` under the
        data root ($GEOMS_DATA, else the repository's data/, as fvm.spec.data)."""
        root = os.environ.get("GEOMS_DATA")
        return (Path(root).expanduser() if root else Path(__file__).resolve().parents[1] / "data") / "packings"

    def packing_key(self, goal: np.ndarray, e0: float, seed: int) -> str:
        """Hash of everything that defines a prepared packing (not damping: applied at load).

        goal: the 3x3 goal stress (Pa, tension-positive); -0.0 and 0.0 are one key (+ 0.0: the two
        spellings of an isotropic goal, np.diag and -p * np.eye(3), prepared it twice)."""
        goal = np.asarray(goal, float)
        if goal.shape != (3, 3):
            raise ValueError(f"packing_key: goal must be a 3x3 stress tensor, got shape {goal.shape}")
        upper = goal[np.triu_indices(3)]                  # xx xy xz yy yz zz
        d, p = self.psd()
        fields = dict(v=CACHE_VERSION[self.boundary], n=self.n_particles, d=[float(x) for x in d], p=[float(x) for x in p],
                      rho=self.density, E=self.e_mod, knks=self.kn_ks, mu=self.mu, mur=self.mu_r,
                      b=self.boundary, seed=int(seed), e0=round(float(e0), 6),
                      s=[round(float(x), 3) + 0.0 for x in upper], etol=self.e_tol, stol=self.stress_tol,
                      dts=self.dt_safety, pss=self.prep_strain_step)
        anisotropic = np.ptp(upper[[0, 3, 5]]) > 0 or np.abs(upper[[1, 2, 4]]).max() > 0
        if self.compaction != "isotropic" and anisotropic:   # isotropic goals: one packing either way
            fields["comp"] = self.compaction
        if self.compaction_rolling != "scaled":
            fields["roll"] = self.compaction_rolling
        if self.preshear:
            fields["pre"] = int(self.preshear)
        p = float(-np.trace(goal) / 3)
        if max(p, self.compaction_floor) != max(p, COMPACTION_FLOOR):   # only where the floor changes
            fields["floor"] = float(self.compaction_floor)             # the compaction stress
        return hashlib.sha1(json.dumps(fields, sort_keys=True).encode()).hexdigest()[:20]

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def _nonnegative(text: str) -> bool:
    try:
        return float(text) >= 0
    except (TypeError, ValueError):
        return False


def young_from_emod(e_mod: float) -> float:
    """YADE `young` giving PFC's kn = E* pi R^2/(2R) = pi E* R/2 for equal spheres."""
    return 0.5 * math.pi * e_mod
