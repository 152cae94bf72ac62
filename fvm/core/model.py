"""Explicit Lagrangian finite-volume host (the model): central-difference time stepping of nodal velocities.

One macro step is the list :attr:`Model.STAGES`, in order (as YADE's ``O.engines``): kinematics (zone
strain rate D and spin W of v(t - dt/2)) -> material (Material.step: effective stress) -> pore pressure
(the pore-pressure model's update, the undrained increment, the total stress + Rayleigh viscous stress)
-> forces (nodal, and the boundary's) -> integrate (gravity, damping: v(t + dt/2) = v + dt F / m) ->
conditions (imposed velocities) -> positions (u(t + dt), time). Plug points: fvm.core.protocol.
Stress arrays tension-positive (Pa); gravity is a vector (m/s^2), z up by default.
"""
from __future__ import annotations

import time as _time

import numpy as np

from ..material.protocol import Material
from . import kernels
from .damping import LocalDamping
from .mesh import Mesh
from .protocol import Damping, PorePressure, VelocityHistory, damping_coefficients

SAFETY_FACTOR = 0.9          # dt = SAFETY_FACTOR x the critical time step
EQUILIBRIUM_RATIO = 1e-5     # static equilibrium: unbalanced-force ratio to reach
EQUILIBRIUM_MAX_STEPS = 200_000


class Model:
    """The host: ``mesh``, ``material`` (fvm.material.protocol), zone ``density`` (kg/m3), ``gravity``
    (m/s2), an optional pore-pressure model ``hydro`` and ``damping`` (fvm.core.protocol); boundary
    conditions through :meth:`add`; a macro step runs :attr:`STAGES`."""

    STAGES = ("kinematics", "material", "pore_pressure", "forces", "integrate", "conditions", "positions")

    def __init__(self, mesh: Mesh, material: Material, density, gravity=(0.0, 0.0, -9.81),
                 hydro: PorePressure | None = None, damping: Damping | None = None, hourglass: bool = True,
                 large_strain: bool = False, safety_factor: float = SAFETY_FACTOR):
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
        # boundary state, written by the conditions' apply() through the boundary methods below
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
        self._stages = tuple(getattr(self, f"_stage_{name}") for name in self.STAGES)

    # -- set-up ---------------------------------------------------------------------------
    def _geometry(self):
        m = self.mesh
        self.b, self.tet_volume = kernels.tet_geometry(self.x, m.tets)
        self.bbar, self.zone_volume = kernels.zone_gradients(m.tets, self.b, self.tet_volume, m.tet_weight,
                                                             m.tet_zone, m.zone_nodes, m.n_zones)
        self.tet_height = kernels.tet_heights(self.x, m.tets)

    def add(self, *conditions):
        """Apply boundary conditions (fvm.core.protocol.Condition), once each."""
        for c in conditions:
            c.apply(self)
        self._has_ties = bool(np.any(self.tie != np.arange(len(self.tie))[:, None]))
        if self._has_ties:  # tied groups move as one: summed mass and dashpots, fixed in time
            self._tied_mass = kernels.tied_sum(np.repeat(self.mass[:, None], 3, 1), self.tie, len(self.tie))
            self._tied_dashpot = kernels.tied_sum(self.dashpot, self.tie, len(self.tie))
        return self

    # -- the boundary methods: what a condition's apply() writes through --------------------
    def fix(self, nodes, axes) -> None:
        """Zero velocity of ``nodes`` along ``axes`` (0, 1, 2)."""
        for a in axes:
            self.fixed[nodes, a] = True

    def release(self, nodes) -> None:
        """Free ``nodes`` along every axis."""
        self.fixed[nodes] = False

    def tie_nodes(self, group, axes) -> None:
        """The nodes of ``group`` move as one along ``axes`` (0, 1, 2)."""
        self.tie[np.ix_(group, axes)] = self.tie[group[0], axes]

    def add_dashpot(self, axis: int, coefficient) -> None:
        """Viscous boundary coefficients [nn] (N s/m) along ``axis``."""
        self.dashpot[:, axis] += coefficient

    def add_load(self, force, nodes=slice(None)) -> None:
        """A constant external force (N) on ``nodes``: [len(nodes), 3], or [nn, 3] on all."""
        self.external_force[nodes] += force

    def add_history(self, condition) -> None:
        """A condition that acts every step: a VelocityHistory (``impose``), else a ForceHistory."""
        (self.velocity_conditions if isinstance(condition, VelocityHistory) else self.force_conditions).append(condition)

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
        stiffness = damping_coefficients(self.damping)[2]
        if stiffness > 0:
            xi = stiffness / dt * skeleton / total
            dt = dt * (np.sqrt(1.0 + xi * xi) - xi)
        return float(dt.min())

    def update_time_step(self, dt: float | None = None):
        self.dt = self.safety_factor * self.critical_time_step() if dt is None else float(dt)
        return self.dt

    # -- one step: the stages ----------------------------------------------------------------
    def step(self):
        """One macro step: each of :attr:`STAGES` in order (the method ``_stage_<name>``), each
        reading what the ones before it left on the model."""
        for stage in self._stages:
            stage()

    def _stage_kinematics(self):
        """Zone velocity gradient, strain rate D and spin W (1/s) of v(t - dt/2); strain += D dt."""
        m = self.mesh
        self._velocity_gradient = kernels.zone_velocity_gradient(self.v, m.zone_nodes, self.bbar)
        self._strain_rate, self._spin = kernels.zone_update(self._velocity_gradient, self.dt, self.strain)

    def _stage_material(self):
        """Effective stress s'(t) [nz,3,3] (Pa) from Material.step, and its moduli K, G [nz] (Pa)."""
        self.effective_stress = self.material.step(self._strain_rate, self.dt, self._spin)
        self._moduli = self.material.moduli()

    def _stage_pore_pressure(self):
        """The pore-pressure model's update, the undrained increment dp = -M alpha tr(D) dt (unless the
        update did it, or the model is held), and the total stress s' - alpha p I + a1 (K tr D I + 2G dev D)."""
        hydro, dt, D = self.hydro, self.dt, self._strain_rate
        bulk, shear = self._moduli
        self._damping_now = damping_coefficients(self.damping)   # this step's (local, a0, a1), integrate's too
        visc = self._damping_now[2]
        coupled = False   # True: the model did the undrained increment too (fvm.core.flow, implicit)
        if hydro is not None and hydro.active:
            coupled = hydro.update(dt, self.gravity, D)   # k = 0: False, the undrained update below bit for bit
        if hydro is not None or visc:
            self._total_stress = kernels.total_stress(
                self.effective_stress, D, dt, self._zero if hydro is None else hydro.pore_pressure,
                self._zero if hydro is None or not hydro.active or coupled else hydro.biot_modulus,
                self._zero if hydro is None else hydro.biot_coefficient, visc, bulk, shear)
        else:
            self._total_stress = self.effective_stress

    def _stage_forces(self):
        """Internal nodal forces F(t) [nn,3] (N) of the total stress; the external ones: constant loads
        plus the force histories at the step's start."""
        m, dt = self.mesh, self.dt
        bulk, shear = self._moduli
        if self.hourglass:
            F = kernels.tet_forces(self._total_stress, self.tet_stress, self._velocity_gradient, self.v, m.tets,
                                   self.b, self.tet_volume, m.tet_weight, m.tet_zone, m.group_ptr, bulk, shear, dt,
                                   m.n_nodes)
        else:
            F = kernels.zone_forces(self._total_stress, m.zone_nodes, self.bbar, self.zone_volume, m.n_nodes)
        self.internal_force = F
        external = self.external_force
        if self.force_conditions:
            external = external.copy()
            for condition in self.force_conditions:
                condition.add_force(external, self.time)
        self._external = external

    def _stage_integrate(self):
        """v(t + dt/2) = v(t - dt/2) + dt (F + external + m g - dashpots - damping) / m on the free DOFs,
        tied groups as one (fvm.core.kernels.advance)."""
        local, mass_damping, _ = self._damping_now
        mass, dashpot = (self._tied_mass, self._tied_dashpot) if self._has_ties else (self._mass3, self.dashpot)
        self._v_new = kernels.advance(self.v, self.internal_force, self._external, self.mass, mass, self.gravity,
                                      dashpot, self.fixed, self.tie, self._has_ties, local, mass_damping, self.dt)

    def _stage_conditions(self):
        """The velocity histories impose v(t + dt/2) on their nodes."""
        for condition in self.velocity_conditions:
            condition.impose(self._v_new, self.v, self.time, self.dt)

    def _stage_positions(self):
        """Acceleration at t, v(t + dt/2), u(t + dt) (and x, the geometry with large strain); time += dt."""
        dt, v_new = self.dt, self._v_new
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
        """Static equilibrium with local damping (pore pressure held): :meth:`run` until the
        unbalanced-force ratio, checked every 10 steps (``progress(k, ratio)`` after each check), is
        below ``ratio``. Resets displacement, strain and velocity afterwards; returns the steps."""
        saved_damping, self.damping = self.damping, LocalDamping(coefficient)
        if self.hydro is not None:
            self.hydro.active = False
        saved_time, first = self.time, self.n_steps
        balanced = False

        def check(model) -> bool:
            nonlocal balanced
            k = model.n_steps - first
            if k % 10:
                return False
            r = model.unbalanced_force_ratio()
            if progress is not None:
                progress(k, r)
            balanced = r < ratio
            return balanced

        try:
            self.run(np.inf, steps=max_steps, stop=check)
            if not balanced:
                raise RuntimeError(f"equilibrium: unbalanced-force ratio {self.unbalanced_force_ratio():.3g} "
                                   f"still above {ratio} after {max_steps} steps")
        finally:
            self.damping = saved_damping
            if self.hydro is not None:
                self.hydro.active = True
        steps = self.n_steps - first
        self.time = saved_time
        if reset:
            self.u[:] = 0.0
            self.v[:] = 0.0
            self._v_previous[:] = 0.0
            self.acceleration[:] = 0.0
            self.strain[:] = 0.0
            self.n_steps = 0
            self._last_dt = 0.0
        return steps

    def run(self, until: float, *callbacks, steps: int | None = None, dt_refresh: int = 0, stop=None) -> float:
        """The one run loop (the shaking, the equilibrium, the estimate, the benchmarks): step while
        ``time < until - dt/2`` (s; the last step ends within dt/2 of ``until``; ``np.inf``: no end
        time), and at most ``steps`` steps. After every step, dt is recomputed from the moduli every
        ``dt_refresh`` steps (0: kept), then each ``callback(model)`` runs in order (one may raise to
        stop the run), then ``stop(model)``: True ends the run. Returns the wall time (s)."""
        start = _time.perf_counter()
        done = 0
        while self.time < until - 0.5 * self.dt and (steps is None or done < steps):
            self.step()
            done += 1
            if dt_refresh and self.n_steps % dt_refresh == 0:
                self.update_time_step()
            for callback in callbacks:
                callback(self)
            if stop is not None and stop(self):
                break
        return _time.perf_counter() - start
