"""A REV's scene: made (a cloud of spheres), saved and loaded as bytes, its friction set."""
from __future__ import annotations

import json
import math

import numpy as np

from ..config import RevConfig
from .common import ENGINE_TYPES, PREP_DAMPING, SPHERE_MASK, engines, materials, matrix3, to_numpy3, yade


class Build:
    """`Rev`'s build part (rev_yade.dem.scene)."""

    def __init__(self, cfg: RevConfig, sid: int):
        self.cfg = cfg
        self.sid = sid
        self.meta: dict = {}
        self.last: dict = {}
        self._grad = None
        self.energy_tracked = False   # energy budget on (track_energy): carried in the scene's bytes

    # ---------------------------------------------------------------- scenes
    @classmethod
    def _fresh(cls, cfg):
        O = yade().O
        sid = O.addScene()
        O.switchToScene(sid)
        return cls(cfg, sid)

    def activate(self):
        O = yade().O
        if O.thisScene != self.sid:
            O.switchToScene(self.sid)

    @classmethod
    def from_bytes(cls, cfg: RevConfig, data: bytes, damping: float | None = None) -> "Build":
        rev = cls._fresh(cfg)
        rev.load_bytes(data, damping)
        return rev

    def load_bytes(self, data: bytes, damping: float | None = None, sort: bool = True):
        """Load a scene saved by :meth:`to_bytes` (a checkpoint's, the packing cache's). Its engines
        must be the REV's own (:data:`ENGINE_TYPES`, by type name): a scene can carry others, e.g. a
        ``PyRunner`` whose command YADE would execute, so any other is refused (``ValueError`` naming
        it, the scene's engines cleared) before anything steps.

        With ``sort`` (default) its interactions come in the order of their ids (``serializeSorted``:
        a scene saved without it is saved once more and reloaded so, and is saved sorted from then
        on). The interaction loop then meets the spheres in the order of their ids. Measured gain
        and its limits in docs/rev_yade_results.md, "DEM step cost (issue 24)" (1.22-1.32 x in one paired
        run at 3000-7000 spheres, 1.0 x at 300; not reproduced by the in-process A/B). Only the order
        in which contact forces are summed changes (round-off; 6 cycles of the undrained cyclic test
        within 0.25 % of p'0). ``sort=False`` keeps the order the bytes hold: the packing
        preparation's own reloads (rev_yade.dem.packing), so that a cache key keeps naming the packing
        it named before issue 24 (tests/test_packing_fingerprint.py, the shipped packings)."""
        y = yade()
        self.activate()
        y.O.stringToScene(bytes(data))
        names = [type(e).__name__ for e in y.O.engines]
        if names != list(ENGINE_TYPES):
            y.O.engines = []
            other = [n for n in names if n not in ENGINE_TYPES] or names
            raise ValueError(f"REV scene refused: engine {other[0]!r} (engines {names}; a REV's are "
                             f"{list(ENGINE_TYPES)}): not the REV's own, nothing of it run")
        if sort and not y.O.interactions.serializeSorted:
            y.O.interactions.serializeSorted = True
            y.O.stringToScene(y.O.sceneToString())
        self.meta = json.loads(y.O.tags["rev_meta"])
        self._grad = to_numpy3(y.O.cell.velGrad) if y.O.periodic else None
        self._cache_bodies()
        if damping is not None:
            self.newton.damping = float(damping)
        self.meta["damping"] = float(self.newton.damping)
        self._resume_energy()

    def to_bytes(self) -> bytes:
        y = yade()
        self.activate()
        y.O.tags["rev_meta"] = json.dumps(self.meta)
        return bytes(y.O.sceneToString())

    def _cache_bodies(self):
        O = yade().O
        self.newton = [e for e in O.engines if type(e).__name__ == "NewtonIntegrator"][0]
        for e in O.engines:            # see engines(): no precomputed rotations (unused, identical physics)
            if type(e).__name__ == "InteractionLoop":
                for f in e.geomDispatcher.functors:
                    if hasattr(f, "updateRotations"):
                        f.updateRotations = False
        self.wall_ids = list(self.meta.get("wall_ids", []))
        ws = set(self.wall_ids)
        self.sphere_ids = np.array([b.id for b in O.bodies if b.id not in ws], int)
        self._ids = self.sphere_ids.tolist()
        self.mass = np.array([O.bodies[int(i)].state.mass for i in self.sphere_ids])
        self.radius = np.array([O.bodies[int(i)].shape.radius for i in self.sphere_ids])
        self.inertia = 0.4 * self.mass * self.radius ** 2
        self.solid_volume = float(np.sum(4.0 / 3.0 * np.pi * self.radius ** 3))
        self.periodic = bool(O.periodic)

    # ---------------------------------------------------------------- building
    @classmethod
    def cloud(cls, cfg: RevConfig, seed: int, porosity: float = 0.65) -> "Build":
        """Non-overlapping random spheres (Toyoura or scaled curve) in a cube, no contacts yet."""
        y = yade()
        O = y.O
        rev = cls._fresh(cfg)
        d, passing = cfg.psd()
        # mass-weighted mean of d^3 from the curve -> expected solid volume of N spheres
        dm = np.sqrt(d[1:] * d[:-1])
        frac = np.diff(passing)
        vs = cfg.n_particles * np.pi / 6 / np.sum(frac / dm ** 3)
        side = (vs / (1 - porosity)) ** (1 / 3)
        periodic = cfg.boundary == "periodic"
        grain, wallmat = materials(cfg)
        O.materials.append(grain)
        sp = y.pack.SpherePack()
        if periodic:
            O.periodic = True
            O.cell.hSize = matrix3(np.eye(3) * side)
        n = sp.makeCloud(y.Vector3(0, 0, 0), y.Vector3(side, side, side), num=cfg.n_particles,
                         periodic=periodic, psdSizes=[float(x) for x in d], psdCumm=[float(x) for x in passing],
                         distributeMass=True, seed=int(seed), porosity=porosity)
        if n != cfg.n_particles:
            raise ValueError(f"cloud: placed {n} of n_particles = {cfg.n_particles} spheres")
        wall_ids = []
        if not periodic:
            O.materials.append(wallmat)
            t = 0.1 * side
            c = np.full(3, side / 2)
            for k in range(3):
                for s in (-1, 1):
                    centre = c.copy()
                    centre[k] += s * (side / 2 + t / 2)
                    ext = np.full(3, side)  # half extents: walls overhang so they stay closed
                    ext[k] = t / 2
                    b = y.utils.box(center=y.Vector3(*centre), extents=y.Vector3(*ext), fixed=True,
                                    material=wallmat, wire=True)
                    b.mask = 1 << (len(wall_ids) + 8)
                    wall_ids.append(O.bodies.append(b))
        for centre, r in sp:
            b = y.utils.sphere(centre, r, material=grain)
            b.mask = SPHERE_MASK | (0b111111 << 8)
            O.bodies.append(b)
        O.engines = engines(cfg, PREP_DAMPING)
        dt_crit = cfg.dt_safety * y.utils.PWaveTimeStep()
        O.dt = dt_crit
        rev.meta = dict(wall_ids=wall_ids, dt_crit=dt_crit, d50=cfg.d50, seed=int(seed),
                        boundary=cfg.boundary, n=cfg.n_particles)
        rev._cache_bodies()
        return rev

    # ---------------------------------------------------------------- friction
    def set_friction(self, mu: float, mu_r: float, walls_mu: float = 0.0):
        """Set grain friction for new contacts and on existing ones (tan phi and rolling cap)."""
        y = yade()
        self.activate()
        O = y.O
        for m in O.materials:
            if m.label == "grain":
                m.frictionAngle = math.atan(mu)
                m.etaRoll = mu_r / 2
        ws = set(self.wall_ids)
        for i in O.interactions:
            if not i.isReal:
                continue
            if i.id1 in ws or i.id2 in ws:
                i.phys.tangensOfFrictionAngle = walls_mu
                continue
            r1, r2 = O.bodies[i.id1].shape.radius, O.bodies[i.id2].shape.radius
            i.phys.tangensOfFrictionAngle = mu
            i.phys.maxRollPl = min(r1, r2) * mu_r / 2
        self.meta["mu"], self.meta["mu_r"] = mu, mu_r
