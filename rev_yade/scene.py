"""One REV = one YADE scene of spheres: building, preparation servo, stepping, homogenisation.

Stress arrays are tension-positive (Pa), force-first: sigma_ij = 1/V sum f_i l_j, symmetrised on
output. Homogenised stress (paper's Eq. 4 after De Saxce et al. 2004, tension-positive form):

    sigma = contact + boundary + inertial
    contact  = 1/V sum_{sphere-sphere c} f_c (x) (x_1 - x_2)          (static Love-Weber, Eq. 2)
    boundary = 1/V sum_{sphere-wall c} f_c^p (x) (x_c - x_p)          (walls only; 0 if periodic)
    inertial = 1/V sum_p F_p (x) (x_p - x_0) = -1/V sum_p m_p (g - a_p) (x) (x_p - x_0)

with F_p the resultant contact force on sphere p (Cundall damping counted with g as a body force),
x_0 the REV centre and x_p wrapped into the periodic cell. The sum equals the boundary-traction
stress 1/V sum_{boundary c} f (x) (x_c - x_0) (walls: what the walls feel).
"""
from __future__ import annotations

import itertools
import json
import math
import operator

import numpy as np

from . import yadeenv
from .config import RevConfig, young_from_emod

SPHERE_MASK = 0b1111111
_XYZ = operator.itemgetter(0, 1, 2)   # a minieigen Vector3's components in one C-level call
PREP_INERTIAL = 5e-3   # inertial-number cap of the preparation servo near the goal
PREP_DAMPING = 0.6     # Cundall damping while preparing (the cache key leaves damping out)
BOOST_MAX_TENSOR = 10.0  # servo: cap of the adaptive factor on the affine moduli, full-tensor goals
WORK_SAMPLE = 8   # DEM steps between the samples of the input work (trapezoid: within 2e-5 of every step, docs)
ENERGY_KEYS = ("work_input", "dissipation_friction", "dissipation_rolling", "dissipation_damping")   # Rev.energies


def _y():
    return yadeenv.load()


def _m3(a):
    a = np.asarray(a, float)
    return _y().Matrix3(*[float(x) for x in a.reshape(9)])


def _np3(m):
    return np.array([[m[i, j] for j in range(3)] for i in range(3)])


def materials(cfg: RevConfig):
    """(grain, wall) CohFrictMat. Grain: young = pi/2 E_mod, poisson = ks/kn, alphaKr = 0.25,
    etaRoll = mu_r/2, no twist: PFC's kn, ks, kr = ks Rbar^2, Mmax = mu_r Rbar Fn for equal radii
    (unequal radii: see docs/rev_yade.md). Wall: frictionless, no rolling resistance."""
    w = _y().w
    young, nu = young_from_emod(cfg.e_mod), 1.0 / cfg.kn_ks
    grain = w.CohFrictMat(young=young, poisson=nu, frictionAngle=math.atan(cfg.mu), density=cfg.density,
                          alphaKr=0.25, alphaKtw=0.0, etaRoll=cfg.mu_r / 2, etaTwist=-1.0,
                          momentRotationLaw=True, isCohesive=False, label="grain")
    wall = w.CohFrictMat(young=young, poisson=nu, frictionAngle=0.0, density=cfg.density,
                         alphaKr=0.0, alphaKtw=0.0, etaRoll=0.0, etaTwist=-1.0,
                         momentRotationLaw=True, isCohesive=False, label="wall")
    return grain, wall


ENGINE_TYPES = ("ForceResetter", "InsertionSortCollider", "InteractionLoop", "NewtonIntegrator")   # engines()


def engines(cfg: RevConfig, damping: float | None = None):
    """The REV's engine list; Cundall damping ``damping`` (default cfg.damping).

    ``Ig2_Sphere_Sphere_ScGeom6D(updateRotations=False)``: the precomputed total twist and bending
    of ScGeom6D serve only the law's total form (``useIncrementalForm=False``) and cohesive contacts;
    the incremental form used here integrates the relative angular velocity instead, so the flag
    changes nothing in the physics (bit for bit: tests/test_rev_engine.py) and saves 15-20 % of a
    DEM step (issue 16 item 6). Scenes saved with it on (older caches) get it off at load."""
    w = _y().w
    damping = cfg.damping if damping is None else damping
    return [
        w.ForceResetter(),
        w.InsertionSortCollider([w.Bo1_Sphere_Aabb(), w.Bo1_Box_Aabb()]),
        w.InteractionLoop([w.Ig2_Sphere_Sphere_ScGeom6D(updateRotations=False), w.Ig2_Box_Sphere_ScGeom6D()],
                          [w.Ip2_CohFrictMat_CohFrictMat_CohFrictPhys()],
                          [w.Law2_ScGeom6D_CohFrictPhys_CohesionMoment(useIncrementalForm=True,
                                                                       always_use_moment_law=True)]),
        w.NewtonIntegrator(damping=damping, gravity=(0, 0, 0)),
    ]


class Rev:
    """A REV living in its own YADE scene (several per process are fine)."""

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
        O = _y().O
        sid = O.addScene()
        O.switchToScene(sid)
        return cls(cfg, sid)

    def activate(self):
        O = _y().O
        if O.thisScene != self.sid:
            O.switchToScene(self.sid)

    @classmethod
    def from_bytes(cls, cfg: RevConfig, data: bytes, damping: float | None = None) -> "Rev":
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
        preparation's own reloads (rev_yade.packing), so that a cache key keeps naming the packing
        it named before issue 24 (tests/test_packing_fingerprint.py, the shipped packings)."""
        y = _y()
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
        self._grad = _np3(y.O.cell.velGrad) if y.O.periodic else None
        self._cache_bodies()
        if damping is not None:
            self.newton.damping = float(damping)
        self.meta["damping"] = float(self.newton.damping)
        self._resume_energy()

    def to_bytes(self) -> bytes:
        y = _y()
        self.activate()
        y.O.tags["rev_meta"] = json.dumps(self.meta)
        return bytes(y.O.sceneToString())

    def _cache_bodies(self):
        O = _y().O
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
    def cloud(cls, cfg: RevConfig, seed: int, porosity: float = 0.65) -> "Rev":
        """Non-overlapping random spheres (Toyoura or scaled curve) in a cube, no contacts yet."""
        y = _y()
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
            O.cell.hSize = _m3(np.eye(3) * side)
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
        y = _y()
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

    # ---------------------------------------------------------------- geometry
    def centre_volume(self):
        """(x0[3], V, H[3,3]): REV centre, volume (m3) and cell/box edge matrix (columns)."""
        O = _y().O
        if self.periodic:
            h = _np3(O.cell.hSize)
            return h @ np.full(3, 0.5), abs(np.linalg.det(h)), h
        lo, hi = np.zeros(3), np.zeros(3)
        for k in range(3):
            bm, bp = O.bodies[self.wall_ids[2 * k]], O.bodies[self.wall_ids[2 * k + 1]]
            lo[k] = bm.state.pos[k] + bm.shape.extents[k]
            hi[k] = bp.state.pos[k] - bp.shape.extents[k]
        return 0.5 * (lo + hi), float(np.prod(hi - lo)), np.diag(hi - lo)

    def positions(self, h: np.ndarray | None = None):
        """Sphere centres [n,3] (m), wrapped into the periodic cell (edge matrix ``h``, default the
        cell's): three bulk calls, no per-sphere Python loop."""
        u = _y().utils
        cols = [u.coordsAndDisplacements(k)[0] for k in range(3)]
        allx = np.fromiter(itertools.chain.from_iterable(cols), float, 3 * len(cols[0])).reshape(3, -1).T
        x = allx[self.sphere_ids] if self.wall_ids else allx
        if self.periodic:
            h = _np3(_y().O.cell.hSize) if h is None else h
            frac = x @ np.linalg.inv(h).T
            x = (frac - np.floor(frac)) @ h.T
        return x

    def forces(self):
        """Resultant contact force on each sphere [n,3] (N). YADE 2023.02a has no bulk accessor of
        the force container: one ``O.forces.f`` call per sphere, its components read by one
        itemgetter call, all chained at C level into numpy (no Python-level loop body)."""
        f = _y().O.forces.f
        n = len(self._ids)
        return np.fromiter(itertools.chain.from_iterable(map(_XYZ, map(f, self._ids))), float, 3 * n).reshape(n, 3)

    def wall_contacts(self):
        """Sphere-wall contacts: (force on sphere [m,3], contact point [m,3], sphere centre [m,3],
        getStress's own term f (x) (x1 - x2) summed [3,3])."""
        O = _y().O
        fs, xc, xp = [], [], []
        gs = np.zeros((3, 3))
        for wid in self.wall_ids:
            for i in O.bodies[wid].intrs():
                if not i.isReal:
                    continue
                f = np.array(i.phys.normalForce + i.phys.shearForce)
                p = i.id2 if i.id1 == wid else i.id1
                x1, x2 = np.array(O.bodies[i.id1].state.pos), np.array(O.bodies[i.id2].state.pos)
                gs += np.outer(f, x1 - x2)
                fs.append(f if i.id2 == p else -f)
                xc.append(np.array(i.geom.contactPoint))
                xp.append(np.array(O.bodies[p].state.pos))
        z = np.zeros((0, 3))
        return (np.array(fs) if fs else z, np.array(xc) if xc else z, np.array(xp) if xp else z, gs)

    # ---------------------------------------------------------------- stress
    def stress_terms(self) -> dict:
        """Unsymmetrised contact, boundary, inertial terms (Pa, tension-positive) and V, x0."""
        y = _y()
        x0, vol, h = self.centre_volume()
        lw = _np3(y.utils.getStress(vol))
        boundary = np.zeros((3, 3))
        if self.wall_ids:
            fw, xc, xp, gs = self.wall_contacts()
            lw -= gs / vol
            boundary = np.einsum("ci,cj->ij", fw, xc - xp) / vol
        inertial = np.einsum("pi,pj->ij", self.forces(), self.positions(h if self.periodic else None) - x0) / vol
        n_wall = len(fw) if self.wall_ids else 0
        return dict(contact=lw, boundary=boundary, inertial=inertial, volume=vol, centre=x0, n_wall=n_wall)

    def servo_stress(self) -> np.ndarray:
        """Cheap quasi-static stress for preparation: Love-Weber (periodic) or wall forces (walls)."""
        y = _y()
        O = y.O
        x0, vol, h = self.centre_volume()
        if self.periodic:
            return _np3(y.utils.getStress(vol))
        s = np.zeros((3, 3))
        for k in range(3):
            area = vol / h[k, k]
            fm, fp = O.forces.f(self.wall_ids[2 * k])[k], O.forces.f(self.wall_ids[2 * k + 1])[k]
            s[k, k] = -0.5 * (fp - fm) / area
        return s

    # ---------------------------------------------------------------- kinematics
    def set_velocity_gradient(self, grad: np.ndarray):
        """Impose the velocity gradient L = D + W (1/s) on the cell or on the six walls."""
        y = _y()
        O = y.O
        grad = np.asarray(grad, float)
        if self.periodic:
            O.cell.velGrad = _m3(grad)
            return
        # each wall moves with the affine velocity of its inner face's centre, x0 +- (L_k/2) e_k
        # (not of the wall body's centre, which lies half a wall thickness further out)
        _, _, h = self.centre_volume()
        for k in range(3):
            for sign, wid in ((-1, self.wall_ids[2 * k]), (1, self.wall_ids[2 * k + 1])):
                O.bodies[wid].state.vel = y.Vector3(*(sign * 0.5 * h[k, k] * grad[:, k]))

    def run_steps(self, n: int):
        step = _y().O.step
        for _ in range(n):
            step()

    def unbalanced(self) -> float:
        return float(_y().utils.unbalancedForce())

    def servo(self, goal: np.ndarray, tol: float, max_steps: int, check_every: int = 10,
              gain: float = 0.5, unbalanced: float = 0.01, mean_only: bool = False, what: str = "servo",
              boost_max: float | None = None) -> int:
        """Drive the REV by strain rate until the quasi-static stress matches ``goal`` [3,3]
        (tension-positive, Pa) within tol * |p_goal| on every component (``mean_only``: on the mean
        stress, by isotropic straining) and the unbalanced force ratio is below ``unbalanced``.

        Strain increment per check (check_every steps) = gain * (iso(err)/(3K) + dev(err)/(2G)) with
        err = stress - goal and K, G the affine moduli of the current contacts (upper bounds, so it
        does not overshoot quasi-statically; refreshed every 20 checks); it compresses or expands,
        capped at ``prep_strain_step`` per step and, near the goal, at I <= PREP_INERTIAL.
        Returns the number of DEM steps; raises RuntimeError (goal, stress, e reached) on failure."""
        self.activate()
        O = _y().O
        O.dt = self.meta["dt_crit"]
        goal = np.asarray(goal, float)
        p = abs(np.trace(goal)) / 3
        # rate caps: prep_strain_step per step while the packing carries < 60 % of p_goal (loose),
        # then also inertial number I = rate d50 / sqrt(p_goal / rho) <= PREP_INERTIAL (quasi-static:
        # at a few kPa the per-step cap alone gives I ~ 0.1, a loose dynamic 'jammed' state that creeps)
        r_gas = self.cfg.prep_strain_step / O.dt
        r_qs = min(r_gas, PREP_INERTIAL * math.sqrt(p / self.cfg.density) / self.meta["d50"])
        mask = np.ones((3, 3)) if self.periodic else np.eye(3)
        eye = np.eye(3)
        steps, k_next, kk, gg = 0, 0, 0.0, 0.0
        prev, boost, n_slow = None, np.ones((3, 3)), np.zeros((3, 3), int)
        b_max = boost_max or (1e4 if mean_only else BOOST_MAX_TENSOR)
        while steps < max_steps:
            s = self.servo_stress()
            err = (s - goal) * mask
            if mean_only:
                err = eye * np.trace(err) / 3
            if np.abs(err).max() < tol * p and steps > 0 and self.unbalanced() < unbalanced:
                break
            if steps >= k_next:
                kk, gg = self.affine_moduli()
                # walls: the stress read at a wall answers its own move at once through the wall
                # layer's contacts, stiffer than the affine bulk (3.5x at N 300, 5x at N 1000):
                # gauged on the affine moduli the loop gain exceeds 2 at N 1000 (two-check cycle)
                affine = 3 * kk if mean_only else kk + 4 * gg / 3
                stiff = np.ones(3) if self.periodic or affine <= 0 else np.maximum(1.0, self.wall_moduli() / affine)
                if mean_only:
                    stiff[:] = stiff.max()
                stiff = np.sqrt(np.outer(stiff, stiff))   # the boost may still reach b_max x affine
                k_next = steps + 20 * check_every
            # adaptive factor: the affine moduli overrate a packing near jamming (non-affine,
            # few contacts) by orders of magnitude; grow while the error shrinks slowly, halve on overshoot
            # (per component: wall REVs have three independent normal stresses)
            # (grow only after 3 slow checks in a row: the stress lags the boundary by a wave transit;
            # capped at 10 for the full tensor, where the packing is already jammed)
            if prev is not None:
                flip = err * prev < 0
                n_slow = np.where(~flip & (np.abs(err) > 0.7 * np.abs(prev)), n_slow + 1, 0)
                boost = np.where(flip, np.maximum(1.0, 0.5 * boost),
                                 np.where(n_slow >= 3, np.minimum(b_max * stiff, 1.3 * boost), boost))
            prev = err
            iso = eye * np.trace(err) / 3
            dev = (err - iso) * mask
            h = check_every * O.dt
            r_iso = iso / (3 * kk * h) if kk > 0 else np.sign(iso) * r_gas
            r_dev = dev / (2 * gg * h) if gg > 0 else np.sign(dev) * r_gas
            rmax = r_gas if abs(np.trace(s)) < 0.6 * p else r_qs
            rate = -gain * boost * (r_iso + r_dev) / stiff
            self.set_velocity_gradient(np.clip(rate, -rmax, rmax) * mask)
            self.run_steps(check_every)
            steps += check_every
        self.set_velocity_gradient(np.zeros((3, 3)))
        if steps >= max_steps:
            _, vol, _ = self.centre_volume()
            raise RuntimeError(f"{what}: stress {np.round(np.diag(s))} Pa did not reach goal {np.round(np.diag(goal))} Pa "
                               f"within {max_steps} DEM steps (tol {tol} of p = {p:.0f} Pa, unbalanced "
                               f"{self.unbalanced():.3g}, e reached {vol / self.solid_volume - 1:.4f})")
        return steps

    # ---------------------------------------------------------------- macro step
    def step(self, grad: np.ndarray, dt_macro: float) -> dict:
        """Advance by exactly dt_macro (s) under velocity gradient grad [3,3]; return measures."""
        self.activate()
        O = _y().O
        n = max(1, math.ceil(dt_macro / self.meta["dt_crit"] - 1e-9))
        if O.dt != dt_macro / n:
            O.dt = dt_macro / n
        grad = np.asarray(grad, float)
        if not self.periodic or not np.array_equal(grad, self._grad):
            self.set_velocity_gradient(grad)  # re-set only when changed: a new velGrad costs a
            self._grad = grad.copy()           # full collider pass in YADE
        if self.energy_tracked:
            self._run_counting_work(n, grad)
        else:
            self.run_steps(n)
        out = self.measure(grad)
        out["n_sub"] = n
        return out

    def measure(self, grad: np.ndarray | None = None) -> dict:
        """Homogenised stress terms and per-REV diagnostics at the current state."""
        self.activate()
        O = _y().O
        grad = np.zeros((3, 3)) if grad is None else np.asarray(grad, float)
        t = self.stress_terms()
        sym = lambda a: 0.5 * (a + a.T)  # noqa: E731
        total = sym(t["contact"] + t["boundary"] + t["inertial"])
        vol = t["volume"]
        n_pp = O.interactions.countReal() - t["n_wall"]
        p = -np.trace(total) / 3
        d = sym(grad)
        rate = float(np.abs(np.linalg.eigvalsh(d)).max())
        inertial_number = rate * self.meta["d50"] / math.sqrt(p / self.cfg.density) if p > 0 else float("nan")
        out = dict(stress=total, stress_contact=sym(t["contact"]), stress_boundary=sym(t["boundary"]),
                   stress_inertial=sym(t["inertial"]), porosity=1 - self.solid_volume / vol,
                   coordination=2.0 * n_pp / len(self.sphere_ids), kinetic_energy=float(_y().utils.kineticEnergy()),
                   inertial_number=inertial_number, volume=vol, time=float(O.time))
        self.last = out
        return out

    # ---------------------------------------------------------------- moduli
    def probe(self, direction: np.ndarray, strain: float = 1e-5, relax: int = 2000, one_sided: bool = False) -> np.ndarray:
        """Quasi-static tangent response [3,3] (Pa per unit strain, = C : direction) to the small
        strain increment ``strain * direction`` (direction: a velocity-gradient pattern, e.g.
        e_z (x) e_z for an oedometric probe). Difference of the relaxed stresses after +-strain
        (central: the mean of loading and unloading) or, ``one_sided``, after 2 x and 1 x strain (the
        tangent in that direction only: loading and unloading differ near a K0 state); each applied
        over 100 DEM steps between two quiet spells of ``relax`` steps (Cundall damping >= 0.8), from
        the same state, so the creep of the quiet spells cancels. The REV is left as it was."""
        data = self.to_bytes()
        zero = np.zeros((3, 3))
        after = []
        amplitudes = (2.0, 1.0) if one_sided else (1.0, -1.0)
        for sign in amplitudes:
            self.load_bytes(data)
            O = _y().O
            O.dt = self.meta["dt_crit"]
            self.newton.damping = max(self.newton.damping, 0.8)
            self.set_velocity_gradient(zero)
            self.run_steps(relax)
            self.set_velocity_gradient(sign * np.asarray(direction, float) * strain / (100 * O.dt))
            self.run_steps(100)
            self.set_velocity_gradient(zero)
            self.run_steps(relax)
            after.append(self.measure()["stress"])
        self.load_bytes(data)
        return (after[0] - after[1]) / ((amplitudes[0] - amplitudes[1]) * strain)

    def wall_moduli(self) -> np.ndarray:
        """Per axis k, the stress change at the walls per unit strain eps_kk (Pa) while the
        packing behind them stays put: mean over the two walls of sum(kn) L_k / (2 A_k)."""
        self.activate()
        O = _y().O
        _, vol, h = self.centre_volume()
        out = np.zeros(3)
        for k in range(3):
            kn = sum(i.phys.kn for w in self.wall_ids[2 * k:2 * k + 2] for i in O.bodies[w].intrs() if i.isReal)
            out[k] = 0.5 * kn * h[k, k] ** 2 / (2 * vol)
        return out

    def moduli(self) -> tuple[float, float]:
        """Bulk and shear moduli (Pa) bounding the stress response this REV returns (the pool's
        ``moduli()``: the host's time step, the element-test driver's step limits): the affine ones;
        with walls scaled up to the walls' immediate stiffness, since the stress read at a wall
        answers the wall's move through the wall layer first (3.5x affine at N 300, 5x at N 1000)
        and, gauged on the affine moduli, the cyclic driver's q overshot by up to 31 % at N 1000."""
        k, g = self.affine_moduli()
        constrained = k + 4 * g / 3
        if self.periodic or constrained <= 0:
            return k, g
        boost = max(1.0, float(self.wall_moduli().max()) / constrained)
        return k * boost, g * boost

    def affine_moduli(self) -> tuple[float, float]:
        """Voigt (affine) bulk and shear moduli (Pa) from contact stiffnesses and branch lengths:
        K = 1/(9V) sum kn l^2, G = 1/V sum l^2 (kn/15 + ks/5). Upper bounds: a safe host dt."""
        self.activate()
        O = _y().O
        _, vol, h = self.centre_volume()
        ws = set(self.wall_ids)
        sk = sg = 0.0
        for i in O.interactions:
            if not i.isReal or i.id1 in ws or i.id2 in ws:
                continue
            l = np.array(O.bodies[i.id1].state.pos) - np.array(O.bodies[i.id2].state.pos)
            if self.periodic:
                l -= h @ np.array([i.cellDist[k] for k in range(3)], float)
            l2 = l @ l
            sk += i.phys.kn * l2
            sg += l2 * (i.phys.kn / 15 + i.phys.ks / 5)
        return sk / (9 * vol), sg / vol

    # ---------------------------------------------------------------- energy budget (issue 25)
    def track_energy(self):
        """Start the REV's energy budget here: YADE's energy tracking on (``O.trackEnergy``: the
        law's friction and rolling dissipation, NewtonIntegrator's damping dissipation; they only
        read the state, the physics is unchanged bit for bit) and the input work set to 0. Both
        travel with the scene's bytes (``O.energy``, the ``rev_meta`` tag)."""
        self.activate()
        O = _y().O
        O.trackEnergy = True
        O.energy.clear()
        self.meta["work_input"] = 0.0
        self.energy_tracked = True
        self._work_prev = self._work_stress()

    def _resume_energy(self):
        self.energy_tracked = bool(_y().O.trackEnergy)
        if self.energy_tracked:
            self._work_prev = self._work_stress()

    def _work_stress(self) -> np.ndarray:
        """V sigma [3,3] (N m, tension-positive, force-first, unsymmetrised) whose power V sigma : L is
        the work done on the REV: periodic, the contact term (getStress: the power that goes into the
        springs and the fluctuations; the affine motion's inertia is the host's); walls, the total
        (what the walls do)."""
        if self.periodic:   # getStress(V) is sum f (x) l / V: with 1 it is V sigma, without the cell's volume
            return _np3(_y().utils.getStress(1.0))
        t = self.stress_terms()
        return (t["contact"] + t["boundary"] + t["inertial"]) * t["volume"]

    def _run_counting_work(self, n: int, grad: np.ndarray):
        """``run_steps(n)`` reading V sigma every WORK_SAMPLE DEM steps (reads only: the same steps bit
        for bit) and adding the input work int V sigma : L dt by the trapezoidal rule on those samples."""
        O = _y().O
        done = 0
        while done < n:
            m = min(WORK_SAMPLE, n - done)
            self.run_steps(m)
            now = self._work_stress()
            self.meta["work_input"] += float(m * O.dt * np.sum(0.5 * (self._work_prev + now) * grad))
            self._work_prev, done = now, done + m

    def energies(self) -> dict:
        """The budget since ``track_energy`` (J, NaN where it is off): work_input, dissipation_friction
        (YADE's shearDissip), dissipation_rolling (bendingDissip), dissipation_damping (nonviscDamp).
        The state terms (elastic, kinetic) are measured, not accumulated (``structure.network_measures``)."""
        if not self.energy_tracked:
            return dict.fromkeys(ENERGY_KEYS, np.nan)
        self.activate()
        e = dict(_y().O.energy.items())
        return dict(work_input=float(self.meta["work_input"]), dissipation_friction=float(e.get("shearDissip", 0.0)),
                    dissipation_rolling=float(e.get("bendingDissip", 0.0)),
                    dissipation_damping=float(e.get("nonviscDamp", 0.0)))

    def microstructure(self) -> dict:
        """Contact-network measures (``structure.network_measures``) and the energy budget of the
        current state; definitions, signs and units in docs/microstructure.md."""
        from .structure import contact_table, network_measures
        return dict(network_measures(contact_table(self), self.sphere_ids), **self.energies())
