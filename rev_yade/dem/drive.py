"""A REV driven: a velocity gradient over a macro step, the stress servo, probes, the energy budget's stepping."""
from __future__ import annotations

import math

import numpy as np

from .common import BOOST_MAX_TENSOR, PREP_INERTIAL, WORK_SAMPLE, matrix3, yade


class Drive:
    """`Rev`'s drive part (rev_yade.dem.scene)."""

    # ---------------------------------------------------------------- kinematics
    def set_velocity_gradient(self, grad: np.ndarray):
        """Impose the velocity gradient L = D + W (1/s) on the cell or on the six walls."""
        y = yade()
        O = y.O
        grad = np.asarray(grad, float)
        if self.periodic:
            O.cell.velGrad = matrix3(grad)
            return
        # each wall moves with the affine velocity of its inner face's centre, x0 +- (L_k/2) e_k
        # (not of the wall body's centre, which lies half a wall thickness further out)
        _, _, h = self.centre_volume()
        for k in range(3):
            for sign, wid in ((-1, self.wall_ids[2 * k]), (1, self.wall_ids[2 * k + 1])):
                O.bodies[wid].state.vel = y.Vector3(*(sign * 0.5 * h[k, k] * grad[:, k]))

    def run_steps(self, n: int):
        step = yade().O.step
        for _ in range(n):
            step()

    def unbalanced(self) -> float:
        return float(yade().utils.unbalancedForce())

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
        O = yade().O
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
        O = yade().O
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
            O = yade().O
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

    # ---------------------------------------------------------------- energy budget (issue 25)
    def track_energy(self):
        """Start the REV's energy budget here: YADE's energy tracking on (``O.trackEnergy``: the
        law's friction and rolling dissipation, NewtonIntegrator's damping dissipation; they only
        read the state, the physics is unchanged bit for bit) and the input work set to 0. Both
        travel with the scene's bytes (``O.energy``, the ``rev_meta`` tag)."""
        self.activate()
        O = yade().O
        O.trackEnergy = True
        O.energy.clear()
        self.meta["work_input"] = 0.0
        self.energy_tracked = True
        self._work_prev = self._work_stress()

    def _resume_energy(self):
        self.energy_tracked = bool(yade().O.trackEnergy)
        if self.energy_tracked:
            self._work_prev = self._work_stress()

    def _run_counting_work(self, n: int, grad: np.ndarray):
        """``run_steps(n)`` reading V sigma every WORK_SAMPLE DEM steps (reads only: the same steps bit
        for bit) and adding the input work int V sigma : L dt by the trapezoidal rule on those samples."""
        O = yade().O
        done = 0
        while done < n:
            m = min(WORK_SAMPLE, n - done)
            self.run_steps(m)
            now = self._work_stress()
            self.meta["work_input"] += float(m * O.dt * np.sum(0.5 * (self._work_prev + now) * grad))
            self._work_prev, done = now, done + m
