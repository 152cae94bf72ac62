"""Explicit Lagrangian finite-volume host (the model): central-difference time stepping of nodal velocities.

One macro step: nodal velocities v(t - dt/2) -> zone strain rate D and spin W -> Material.step
-> effective stress -> pore pressure (undrained, or with flow one implicit Darcy + undrained step) -> total stress
(+ Rayleigh viscous stress) -> nodal forces + gravity + boundary forces -> damping -> v(t + dt/2) = v + dt F / m.
Stress arrays tension-positive (Pa); gravity is a vector (m/s^2), z up by default.
"""
from __future__ import annotations

import time as _time

import numpy as np

from ..material.protocol import Material
from . import kernels
from .damping import LocalDamping, RayleighDamping
from .mesh import Mesh

SAFETY_FACTOR = 0.9          # dt = SAFETY_FACTOR x the critical time step
EQUILIBRIUM_RATIO = 1e-5     # static equilibrium: unbalanced-force ratio to reach
EQUILIBRIUM_MAX_STEPS = 200_000


class Model:
    def __init__(self, mesh: Mesh, material: Material, density, gravity=(0.0, 0.0, -9.81),
                 hydro=None, damping=None, hourglass: bool = True, large_strain: bool = False,
                 safety_factor: float = SAFETY_FACTOR):
        self.mesh, self.material, self.hydro, self.damping = mesh, material, hydro, damping
        nz, nn = mesh.n_zones, mesh.n_nodes
        self.density = np.broadcast_to(np.asarray(density, float), (nz,)).copy()
        if np.any(self.density <= 0):
            raise ValueError(f"model: density must be > 0 kg/m3, got {self.density.min()}")
        if not 0 < safety_factor <= 1:
            raise ValueError(f"model: safety_factor must be in (0, 1], got {safety_factor}")
        self.gravity = np.asarray(gravity, float)
        self.hourglass, self.large_strain, self.safety_factor = hourglass, large_strain, safety_factor
        self.x = mesh.nodes.copy()
        self.u = np.zeros((nn, 3))
        self.v = np.zeros((nn, 3))
        self.acceleration = np.zeros((nn, 3))
        self._geometry()
        zone_mass = self.density[mesh.tet_zone] * self.tet_volume * mesh.tet_weight / 4.0
        self.mass = np.bincount(mesh.tets.ravel(), np.repeat(zone_mass, 4), minlength=nn)
        self._mass3 = np.repeat(self.mass[:, None], 3, axis=1)
        # boundary state, filled by the conditions' apply() (fvm.core.boundary)
        self.fixed = np.zeros((nn, 3), bool)
        self.velocity_conditions: list = []   # impose(v_new, v_old, time, dt) after each velocity update
        self.external_force = np.zeros((nn, 3))
        self.dashpot = np.zeros((nn, 3))
        self.force_conditions: list = []      # add_force(external, time) at the start of each step
        self.tie = np.repeat(np.arange(nn)[:, None], 3, axis=1)   # [nn,3]: each DOF's tie-group representative
        self._has_ties = False
        # zone state
        self.effective_stress = np.zeros((nz, 3, 3))
        self.strain = np.zeros((nz, 3, 3))
        self.tet_stress = np.zeros((len(mesh.tets), 3, 3))
        self._zero = np.zeros(nz)
        self.internal_force = np.zeros((nn, 3))
        self.time = 0.0
        self.n_steps = 0
        self.dt = None
        self._v_previous = np.zeros((nn, 3))
        self._last_dt = 0.0   # dt of the last step (0 before any): kinematics at the stress time

    # -- set-up ---------------------------------------------------------------------------
    def _geometry(self):
        m = self.mesh
        self.b, self.tet_volume = kernels.tet_geometry(self.x, m.tets)
        self.bbar, self.zone_volume = kernels.zone_gradients(m.tets, self.b, self.tet_volume, m.tet_weight,
                                                             m.tet_zone, m.zone_nodes, m.n_zones)
        self.tet_height = kernels.tet_heights(self.x, m.tets)

    def add(self, *conditions):
        for c in conditions:
            c.apply(self)
        self._has_ties = bool(np.any(self.tie != np.arange(len(self.tie))[:, None]))
        if self._has_ties:  # tied groups move as one: summed mass and dashpots, fixed in time
            self._tied_mass = kernels.tied_sum(np.repeat(self.mass[:, None], 3, 1), self.tie, len(self.tie))
            self._tied_dashpot = kernels.tied_sum(self.dashpot, self.tie, len(self.tie))
        return self

    def initialize(self, effective_stress, pore_pressure=None, **zone_data):
        """Initial effective stress [nz,3,3] (tension +) and pore pressure [nz] (Pa)."""
        self.effective_stress = np.array(effective_stress, float)
        self.material.initialize(self.effective_stress, **zone_data)
        if self.hydro is not None:
            self.hydro.initialize(np.zeros(self.mesh.n_zones) if pore_pressure is None else pore_pressure)
        self.update_time_step()

    # -- time step ------------------------------------------------------------------------
    def critical_time_step(self) -> float:
        """Smallest tet height over the P-wave speed (with the undrained alpha^2 M term), shortened
        where stiffness-proportional Rayleigh damping acts. Its viscous stress uses the skeleton
        moduli only, so its ratio at the highest frequency is xi = (a1/dt0) * M_skeleton/M_total."""
        bulk, shear = self.material.moduli()
        skeleton = bulk + 4.0 * shear / 3.0
        total = skeleton if self.hydro is None else skeleton + self.hydro.extra_p_modulus()
        zone_h = np.full(self.mesh.n_zones, np.inf)
        np.minimum.at(zone_h, self.mesh.tet_zone, self.tet_height)
        dt = zone_h / np.sqrt(total / self.density)
        if isinstance(self.damping, RayleighDamping):
            xi = self.damping.stiffness_coefficient / dt * skeleton / total
            dt = dt * (np.sqrt(1.0 + xi * xi) - xi)
        return float(dt.min())

    def update_time_step(self, dt: float | None = None):
        self.dt = self.safety_factor * self.critical_time_step() if dt is None else float(dt)
        return self.dt

    # -- one step -------------------------------------------------------------------------
    def step(self):
        m, dt, hydro = self.mesh, self.dt, self.hydro
        zone_L = kernels.zone_velocity_gradient(self.v, m.zone_nodes, self.bbar)
        D, W = kernels.zone_update(zone_L, dt, self.strain)
        self.effective_stress = self.material.step(D, dt, W)
        bulk, shear = self.material.moduli()
        local, mass_damping, visc = self._damping_coefficients()
        coupled = False   # True: the flow did the undrained increment too (fvm.core.flow, implicit)
        if hydro is not None and hydro.active and hasattr(hydro, "flow"):
            coupled = hydro.flow(dt, self.gravity, D)   # k = 0: False, the undrained update below bit for bit
        if hydro is not None or visc:
            total = kernels.total_stress(
                self.effective_stress, D, dt, self._zero if hydro is None else hydro.pore_pressure,
                self._zero if hydro is None or not hydro.active or coupled else hydro.biot_modulus,
                self._zero if hydro is None else hydro.biot_coefficient, visc, bulk, shear)
        else:
            total = self.effective_stress
        if self.hourglass:
            F = kernels.tet_forces(total, self.tet_stress, zone_L, self.v, m.tets, self.b, self.tet_volume,
                                   m.tet_weight, m.tet_zone, m.group_ptr, bulk, shear, dt, m.n_nodes)
        else:
            F = kernels.zone_forces(total, m.zone_nodes, self.bbar, self.zone_volume, m.n_nodes)
        self.internal_force = F
        external = self.external_force
        if self.force_conditions:
            external = external.copy()
            for condition in self.force_conditions:
                condition.add_force(external, self.time)
        mass, dashpot = (self._tied_mass, self._tied_dashpot) if self._has_ties else (self._mass3, self.dashpot)
        v_new = kernels.advance(self.v, F, external, self.mass, mass, self.gravity, dashpot, self.fixed, self.tie,
                                self._has_ties, local, mass_damping, dt)
        for condition in self.velocity_conditions:
            condition.impose(v_new, self.v, self.time, dt)
        self.acceleration = (v_new - self.v) / dt
        self._v_previous = self.v
        self.v = v_new
        self.u += v_new * dt
        if self.large_strain:
            self.x += v_new * dt
            self._geometry()
        self.time += dt
        self._last_dt = dt
        self.n_steps += 1

    def state_time(self) -> float:
        """Time (s) of the zone state (stress, strain, pore pressure) and of ``acceleration``: the
        last step computed them at its start, t = time - dt, while it advanced the velocities to
        t + dt/2 and the displacements to t + dt (central difference)."""
        return self.time - self._last_dt

    def kinematics(self) -> dict[str, np.ndarray]:
        """Nodal acceleration, velocity and displacement [nn,3] (m/s2, m/s, m), all at
        :meth:`state_time`: v(t) = (v(t - dt/2) + v(t + dt/2)) / 2, u(t) = u(t + dt) - dt v(t + dt/2)."""
        return {"acceleration": self.acceleration, "velocity": 0.5 * (self._v_previous + self.v),
                "displacement": self.u - self._last_dt * self.v}

    # -- state (checkpoints) --------------------------------------------------------------
    _STATE_ARRAYS = ("x", "u", "v", "_v_previous", "acceleration", "strain", "tet_stress", "effective_stress",
                     "internal_force", "external_force", "fixed")

    def state(self, material: bool = True) -> dict:
        """Everything a continued run needs, as copies: time, step count, dt, the nodal and zone
        arrays, pore pressure and the material's ``state()`` (``material=False``: without it, the
        host's part alone). The boundary conditions are not in it: they are rebuilt from the config
        (a compliant base's reactions live in external_force)."""
        out = {key: np.array(getattr(self, key), copy=True) for key in self._STATE_ARRAYS}
        out.update(time=self.time, n_steps=self.n_steps, dt=self.dt, last_dt=self._last_dt,
                   pore_pressure=None if self.hydro is None else self.hydro.pore_pressure.copy())
        if material:
            out["material"] = self.material.state()
        return out

    def restore(self, state: dict) -> None:
        """Continue from a :meth:`state` (the same mesh, material and boundary conditions)."""
        for key in self._STATE_ARRAYS:
            setattr(self, key, np.array(state[key], copy=True))
        self.time, self.n_steps, self.dt, self._last_dt = (state[k] for k in ("time", "n_steps", "dt", "last_dt"))
        if self.hydro is not None:
            self.hydro.pore_pressure = np.array(state["pore_pressure"], copy=True)
        self.material.restore(state["material"])

    def _damping_coefficients(self) -> tuple[float, float, float]:
        """(local coefficient, mass-proportional a0 in 1/s, stiffness-proportional a1 in s)."""
        d = self.damping
        if isinstance(d, LocalDamping):
            return d.coefficient, 0.0, 0.0
        if isinstance(d, RayleighDamping):
            return 0.0, d.mass_coefficient, d.stiffness_coefficient
        return 0.0, 0.0, 0.0

    # -- diagnostics ----------------------------------------------------------------------
    def pore_pressure(self):
        return np.zeros(self.mesh.n_zones) if self.hydro is None else self.hydro.pore_pressure

    def kinetic_energy(self) -> float:
        """1/2 m v(t-dt/2).v(t+dt/2): the kinetic energy the central-difference scheme conserves (J)."""
        return 0.5 * float(np.sum(self.mass[:, None] * self._v_previous * self.v))

    def unbalanced_force_ratio(self) -> float:
        F = self.internal_force + self.mass[:, None] * self.gravity + self.external_force
        free = ~self.fixed
        if self._has_ties:
            F = kernels.tied_sum(F, self.tie, len(self.tie))
        reference = np.mean(np.linalg.norm(self.internal_force, axis=1)) + 1e-300
        return float(np.max(np.abs(F[free]), initial=0.0) / reference)

    def solve_equilibrium(self, ratio: float = EQUILIBRIUM_RATIO, max_steps: int = EQUILIBRIUM_MAX_STEPS,
                          coefficient: float = LocalDamping.coefficient,
                          reset: bool = True, progress=None) -> int:
        """Static equilibrium with local damping (pore pressure held), until the unbalanced-force
        ratio is below ``ratio``. Resets displacement, strain and velocity afterwards."""
        saved_damping, self.damping = self.damping, LocalDamping(coefficient)
        if self.hydro is not None:
            self.hydro.active = False
        saved_time = self.time
        try:
            for k in range(1, max_steps + 1):
                self.step()
                if k % 10 == 0:
                    r = self.unbalanced_force_ratio()
                    if progress is not None:
                        progress(k, r)
                    if r < ratio:
                        break
            else:
                raise RuntimeError(f"equilibrium: unbalanced-force ratio {self.unbalanced_force_ratio():.3g} "
                                   f"still above {ratio} after {max_steps} steps")
        finally:
            self.damping = saved_damping
            if self.hydro is not None:
                self.hydro.active = True
        self.time = saved_time
        if reset:
            self.u[:] = 0.0
            self.v[:] = 0.0
            self._v_previous[:] = 0.0
            self.acceleration[:] = 0.0
            self.strain[:] = 0.0
            self.n_steps = 0
            self._last_dt = 0.0
        return k

    def run(self, until: float, *callbacks, steps: int | None = None, dt_refresh: int = 0) -> float:
        """The run loop: step while ``time < until - dt/2`` (s; the last step ends within dt/2 of
        ``until``), and at most ``steps`` steps. After every step, dt is recomputed from the moduli
        every ``dt_refresh`` steps (0: kept), then each ``callback(model)`` runs in order (one may
        raise to stop the run). Returns the wall time (s)."""
        start = _time.perf_counter()
        done = 0
        while self.time < until - 0.5 * self.dt and (steps is None or done < steps):
            self.step()
            done += 1
            if dt_refresh and self.n_steps % dt_refresh == 0:
                self.update_time_step()
            for callback in callbacks:
                callback(self)
        return _time.perf_counter() - start
