"""A REV measured: the homogenised stress and its terms, moduli, energies, microstructure."""
from __future__ import annotations

import itertools
import math

import numpy as np

from .common import ENERGY_KEYS, XYZ, to_numpy3, yade


class Measure:
    """`Rev`'s measure part (rev_yade.dem.scene)."""

    # ---------------------------------------------------------------- geometry
    def centre_volume(self):
        """(x0[3], V, H[3,3]): REV centre, volume (m3) and cell/box edge matrix (columns)."""
        O = yade().O
        if self.periodic:
            h = to_numpy3(O.cell.hSize)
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
        u = yade().utils
        cols = [u.coordsAndDisplacements(k)[0] for k in range(3)]
        allx = np.fromiter(itertools.chain.from_iterable(cols), float, 3 * len(cols[0])).reshape(3, -1).T
        x = allx[self.sphere_ids] if self.wall_ids else allx
        if self.periodic:
            h = to_numpy3(yade().O.cell.hSize) if h is None else h
            frac = x @ np.linalg.inv(h).T
            x = (frac - np.floor(frac)) @ h.T
        return x

    def forces(self):
        """Resultant contact force on each sphere [n,3] (N). YADE 2023.02a has no bulk accessor of
        the force container: one ``O.forces.f`` call per sphere, its components read by one
        itemgetter call, all chained at C level into numpy (no Python-level loop body)."""
        f = yade().O.forces.f
        n = len(self._ids)
        return np.fromiter(itertools.chain.from_iterable(map(XYZ, map(f, self._ids))), float, 3 * n).reshape(n, 3)

    def wall_contacts(self):
        """Sphere-wall contacts: (force on sphere [m,3], contact point [m,3], sphere centre [m,3],
        getStress's own term f (x) (x1 - x2) summed [3,3])."""
        O = yade().O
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
        y = yade()
        x0, vol, h = self.centre_volume()
        lw = to_numpy3(y.utils.getStress(vol))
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
        y = yade()
        O = y.O
        x0, vol, h = self.centre_volume()
        if self.periodic:
            return to_numpy3(y.utils.getStress(vol))
        s = np.zeros((3, 3))
        for k in range(3):
            area = vol / h[k, k]
            fm, fp = O.forces.f(self.wall_ids[2 * k])[k], O.forces.f(self.wall_ids[2 * k + 1])[k]
            s[k, k] = -0.5 * (fp - fm) / area
        return s

    def measure(self, grad: np.ndarray | None = None) -> dict:
        """Homogenised stress terms and per-REV diagnostics at the current state."""
        self.activate()
        O = yade().O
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
                   coordination=2.0 * n_pp / len(self.sphere_ids), kinetic_energy=float(yade().utils.kineticEnergy()),
                   inertial_number=inertial_number, volume=vol, time=float(O.time))
        self.last = out
        return out

    def wall_moduli(self) -> np.ndarray:
        """Per axis k, the stress change at the walls per unit strain eps_kk (Pa) while the
        packing behind them stays put: mean over the two walls of sum(kn) L_k / (2 A_k)."""
        self.activate()
        O = yade().O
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
        O = yade().O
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

    def _work_stress(self) -> np.ndarray:
        """V sigma [3,3] (N m, tension-positive, force-first, unsymmetrised) whose power V sigma : L is
        the work done on the REV: periodic, the contact term (getStress: the power that goes into the
        springs and the fluctuations; the affine motion's inertia is the host's); walls, the total
        (what the walls do)."""
        if self.periodic:   # getStress(V) is sum f (x) l / V: with 1 it is V sigma, without the cell's volume
            return to_numpy3(yade().utils.getStress(1.0))
        t = self.stress_terms()
        return (t["contact"] + t["boundary"] + t["inertial"]) * t["volume"]

    def energies(self) -> dict:
        """The budget since ``track_energy`` (J, NaN where it is off): work_input, dissipation_friction
        (YADE's shearDissip), dissipation_rolling (bendingDissip), dissipation_damping (nonviscDamp).
        The state terms (elastic, kinetic) are measured, not accumulated (``structure.network_measures``)."""
        if not self.energy_tracked:
            return dict.fromkeys(ENERGY_KEYS, np.nan)
        self.activate()
        e = dict(yade().O.energy.items())
        return dict(work_input=float(self.meta["work_input"]), dissipation_friction=float(e.get("shearDissip", 0.0)),
                    dissipation_rolling=float(e.get("bendingDissip", 0.0)),
                    dissipation_damping=float(e.get("nonviscDamp", 0.0)))

    def microstructure(self) -> dict:
        """Contact-network measures (``structure.network_measures``) and the energy budget of the
        current state; definitions, signs and units in docs/microstructure.md."""
        from .structure import contact_table, network_measures
        return dict(network_measures(contact_table(self), self.sphere_ids), **self.energies())
