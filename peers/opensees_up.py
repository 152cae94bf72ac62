"""OpenSees u-p soil column (``quadUP``, openseespy): the peer of the host's Darcy flow (issue 17).

A 1-D saturated elastic column as a stack of plane-strain ``quadUP`` elements (one per zone, two
nodes per level, the levels tied with ``equalDOF`` on u_x, u_y and p), base fixed and impermeable,
surface drained (p = 0) and free. OpenSees conventions stay in this module:

- units SI (Pa, m, s, kg); OpenSees stress tension-positive, its pore pressure positive in
  compression (the host's sign) and read as the *velocity* of DOF 3 (quadUP puts 1/M in the mass
  matrix and the coupling and permeability matrices in the damping matrix);
- ``quadUP``'s permeability argument is a mobility, k / gamma_w (m2/(Pa s)): its fluid body force is
  rho_f perm b, Darcy w = -perm (grad p - rho_f b); gamma_w = rho_w 9.81 as in ``fvm.core.flow``.
  The dynamic seepage force (rho_f u'' in Darcy) is commented out in FourNodeQuadUP.cpp, as the
  host leaves it out too;
- no gravity: pore pressure and stresses are the excess over the geostatic state (linear elastic);
- shaking is ``UniformExcitation`` (relative response); reported accelerations are absolute
  (relative + base).

Time integration: Newmark, average acceleration (gamma 1/2, beta 1/4) for shaking; Newmark with
gamma 1, beta 0.5625 (dissipative: backward Euler on the pore pressure) for the quasi-static
consolidation check, where gamma 0.6 left undamped P-wave ringing. Rayleigh damping ``a0 M + a1 K`` acts
on the solid mass and the skeleton stiffness only (quadUP's stiffness is the skeleton's), as the
host's Rayleigh damping does.
"""
from __future__ import annotations

import time as _time
from dataclasses import dataclass

import numpy as np

from .opensees_env import opensees, quiet

GAMMA_G = 9.81   # m/s2, as fvm.core.flow.GAMMA_G


@dataclass(frozen=True)
class UpColumn:
    """A saturated elastic column: ``n_zones`` elements over ``height`` (m), shear modulus (Pa),
    Poisson ratio, saturated density (kg/m3), Biot modulus M (Pa, alpha = 1: quadUP's combined
    bulk modulus), hydraulic conductivity k (m/s, isotropic), Rayleigh coefficients a0 (1/s), a1 (s)."""
    n_zones: int = 10
    height: float = 10.0
    shear_modulus: float = 80e6
    poisson: float = 0.3
    density: float = 2000.0
    biot_modulus: float = 2e9
    permeability: float = 1e-4
    water_density: float = 1000.0
    width: float = 1.0
    a0: float = 0.0
    a1: float = 0.0

    def __post_init__(self):
        for name in ("height", "shear_modulus", "density", "biot_modulus", "water_density", "width"):
            if not getattr(self, name) > 0:
                raise ValueError(f"UpColumn: {name} must be > 0, got {getattr(self, name)!r}")
        if not self.permeability >= 0:
            raise ValueError(f"UpColumn: permeability must be >= 0 m/s, got {self.permeability!r}")
        if not -1 < self.poisson < 0.5:
            raise ValueError(f"UpColumn: poisson must be in (-1, 0.5), got {self.poisson!r}")

    @property
    def constrained_modulus(self) -> float:
        """E_oed = K + 4G/3 (Pa)."""
        return 2 * self.shear_modulus * (1 - self.poisson) / (1 - 2 * self.poisson)

    @property
    def young(self) -> float:
        return 2 * self.shear_modulus * (1 + self.poisson)


def _build(ops, c: UpColumn):
    """Nodes 2 per level (tags 1.. bottom to top: 2i+1 at x = 0, 2i+2 at x = width), elements, ties."""
    ops.wipe()
    ops.model("basic", "-ndm", 2, "-ndf", 3)
    dz = c.height / c.n_zones
    for i in range(c.n_zones + 1):
        ops.node(2 * i + 1, 0.0, i * dz)
        ops.node(2 * i + 2, c.width, i * dz)
    ops.fix(1, 1, 1, 0)
    ops.fix(2, 1, 1, 0)
    top = 2 * c.n_zones + 1
    ops.fix(top, 0, 0, 1)
    ops.fix(top + 1, 0, 0, 1)
    for i in range(1, c.n_zones + 1):   # p is fixed at the top level: tie it below only
        ops.equalDOF(2 * i + 1, 2 * i + 2, *((1, 2) if i == c.n_zones else (1, 2, 3)))
    ops.nDMaterial("ElasticIsotropic", 1, c.young, c.poisson, c.density)
    perm = c.permeability / (c.water_density * GAMMA_G)
    for e in range(c.n_zones):
        n = (2 * e + 1, 2 * e + 2, 2 * e + 4, 2 * e + 3)
        ops.element("quadUP", e + 1, *n, 1.0, 1, c.biot_modulus, c.water_density, perm, perm, 0.0, 0.0)
    return top


def _analysis(ops, gamma=0.5, beta=0.25):
    ops.constraints("Transformation")
    ops.numberer("RCM")
    ops.system("BandGeneral")
    ops.test("NormDispIncr", 1e-12, 20, 0)
    ops.algorithm("Linear")
    ops.integrator("Newmark", gamma, beta)
    ops.analysis("Transient")


@dataclass
class UpResult:
    """Histories at the analysis times: ``surface_acceleration`` (m/s2, absolute, vertical),
    ``pore_pressure`` [n, levels] (Pa, excess, compression +) at node ``depth`` [levels] (m)."""
    time: np.ndarray
    surface_acceleration: np.ndarray
    pore_pressure: np.ndarray
    depth: np.ndarray
    wall: float = 0.0


def vertical_shaking(c: UpColumn, motion_time, motion_acc, dt: float, duration: float | None = None) -> UpResult:
    """The column shaken vertically at its base by the acceleration history (s, m/s2), sampled every
    ``dt`` (s) up to ``duration`` (default: the record's)."""
    ops = opensees()
    t_rec, a_rec = np.asarray(motion_time, float), np.asarray(motion_acc, float)
    duration = float(t_rec[-1]) if duration is None else float(duration)
    start = _time.perf_counter()
    with quiet():
        top = _build(ops, c)
        if c.a0 or c.a1:
            ops.rayleigh(c.a0, c.a1, 0.0, 0.0)
        ops.timeSeries("Path", 1, "-time", *t_rec.tolist(), "-values", *a_rec.tolist())
        ops.pattern("UniformExcitation", 1, 2, "-accel", 1)
        _analysis(ops)
        n = int(round(duration / dt))
        time, acc, pore = np.zeros(n + 1), np.zeros(n + 1), np.zeros((n + 1, c.n_zones + 1))
        for k in range(1, n + 1):
            if ops.analyze(1, dt) != 0:
                raise RuntimeError(f"OpenSees u-p column: analysis failed at t = {k * dt:.4f} s")
            t = ops.getTime()
            time[k] = t
            acc[k] = ops.nodeAccel(top, 2) + np.interp(t, t_rec, a_rec)
            pore[k] = [ops.nodeVel(2 * i + 1, 3) for i in range(c.n_zones + 1)]
        ops.wipe()
    depth = c.height - np.arange(c.n_zones + 1) * c.height / c.n_zones
    return UpResult(time, acc, pore, depth, _time.perf_counter() - start)


def consolidation(c: UpColumn, load: float, time_factors, steps_per_unit: int = 1600) -> np.ndarray:
    """Terzaghi check of the harness: ``load`` (Pa, compression) applied at t = 0 on the surface
    (drained top, impermeable base), no inertia to speak of (the time steps are far longer than the
    wave transit; dissipative Newmark). Returns the degree of consolidation from the settlement at
    ``time_factors`` (T_v = c_v t / H^2, c_v = k / (gamma_w (1/M + 1/E_oed))), taking the undrained
    and drained settlements from their closed forms."""
    ops = opensees()
    e_oed, m = c.constrained_modulus, c.biot_modulus
    cv = c.permeability / (c.water_density * GAMMA_G) / (1 / m + 1 / e_oed)
    t_end = max(time_factors) * c.height ** 2 / cv
    dt = c.height ** 2 / cv / steps_per_unit
    with quiet():
        top = _build(ops, c)
        ops.timeSeries("Constant", 1)
        ops.pattern("Plain", 1, 1)
        ops.load(top, 0.0, -0.5 * load * c.width, 0.0)
        ops.load(top + 1, 0.0, -0.5 * load * c.width, 0.0)
        _analysis(ops, gamma=1.0, beta=0.5625)
        s_u = load * c.height / (e_oed + m)        # undrained settlement
        s_d = load * c.height / e_oed              # drained settlement
        times, settlement = [0.0], [s_u]
        while ops.getTime() < t_end + 0.5 * dt:
            ops.analyze(1, dt)
            times.append(ops.getTime())
            settlement.append(-ops.nodeDisp(top, 2))
        ops.wipe()
    tv = cv * np.array(times) / c.height ** 2
    degree = (np.array(settlement) - s_u) / (s_d - s_u)
    return np.interp(time_factors, tv, degree)


def nrmse(reference, other) -> float:
    """RMS of the difference over the peak |reference| (one number per pair of histories)."""
    reference, other = np.asarray(reference, float), np.asarray(other, float)
    return float(np.sqrt(np.mean((other - reference) ** 2)) / np.abs(reference).max())


# -- the host's side of the comparison ---------------------------------------------------------------
def host_config(c: UpColumn, record: str, pga: float, strongest: float, ratio: float, frequency: float) -> str:
    """The TOML of the same column for ``python -m fvm`` (flow, drained surface, tied sides, rigid
    base shaken vertically by the record's strongest window scaled to ``pga`` g, Rayleigh damping)."""
    return f"""
[run]
engine = "elastic"
output_interval = 0.005
[mesh]
kind = "column"
zones = {c.n_zones}
zone_size = [{c.width}, {c.width}, {c.height / c.n_zones}]
[soil]
density = {c.density}
k0 = 0.5
[material]
shear_modulus = {c.shear_modulus}
poisson = {c.poisson}
[water]
table = {c.height}
biot_modulus = {c.biot_modulus}
biot_coefficient = 1.0
density = {c.water_density}
drainage = "flow"
permeability = {c.permeability}
drained = ["zmax"]
[motion]
file = "{record}"
pga = {pga}
strongest = {strongest}
direction = "z"
[boundary]
base = "rigid"
lateral = "tied"
[damping]
kind = "rayleigh"
ratio = {ratio}
frequency = {frequency}
"""


def host_vertical_shaking(config) -> UpResult:
    """Run the host's column of a parsed config (``fvm.spec.sections.RunConfig``): geostatic
    equilibrium, then the motion; returns the surface acceleration (absolute, vertical) and the
    zone excess pore pressures (at the zone depths) at every step's stress time."""
    from fvm.site.column import attach_base_motion, build_model, prepare_motion
    start = _time.perf_counter()
    model = build_model(config)
    model.solve_equilibrium(config.equilibrium.ratio, config.equilibrium.max_steps)
    motion = prepare_motion(config)
    attach_base_motion(model, motion, config)
    top = int(model.mesh.node_sets["zmax"][0])
    p0 = model.pore_pressure().copy()
    rows = []
    model.run(motion.duration, lambda m: rows.append((m.state_time(), m.acceleration[top, 2],
                                                      *(m.pore_pressure() - p0))), dt_refresh=100)
    rows = np.array(rows)
    z = model.mesh.zone_centroids()[:, 2]
    surface = float(model.mesh.nodes[:, 2].max())
    return UpResult(rows[:, 0], rows[:, 1], rows[:, 2:], surface - z, _time.perf_counter() - start)


def at_depth(result: UpResult, depth: float) -> np.ndarray:
    """Pore-pressure history at ``depth`` (m), linear between the two nearest recorded depths."""
    order = np.argsort(result.depth)
    d, p = result.depth[order], result.pore_pressure[:, order]
    return np.array([np.interp(depth, d, row) for row in p])


def side_by_side(permeability: float, record: str, pga: float = 0.8, strongest: float = 5.0,
                 ratio: float = 0.02, frequency: float = 5.0, n_zones: int = 10, depth: float = 5.0):
    """The host (flow) and OpenSees (quadUP) columns shaken vertically by ``record`` (scaled to
    ``pga`` g, its ``strongest`` s), Rayleigh damping ``ratio`` at ``frequency`` Hz, on the record's
    time grid over the host's time span. -> (grid, {"acceleration" | "pore_pressure": (host, peer)},
    host result, peer result); surface acceleration m/s2, excess pore pressure at ``depth`` m, Pa."""
    import tomllib

    from fvm.spec import config
    from fvm.core.damping import RayleighDamping
    from fvm.site.column import prepare_motion

    ray = RayleighDamping(ratio, frequency)
    c = UpColumn(n_zones=n_zones, permeability=permeability, a0=ray.mass_coefficient, a1=ray.stiffness_coefficient)
    cfg = config.parse(tomllib.loads(host_config(c, record, pga, strongest, ray.ratio, ray.frequency)))
    host = host_vertical_shaking(cfg)
    motion = prepare_motion(cfg)
    peer = vertical_shaking(c, motion.time, motion.acc, 5e-4)
    grid = motion.time[(motion.time >= host.time[0]) & (motion.time <= host.time[-1])]
    pairs = {name: (np.interp(grid, host.time, h), np.interp(grid, peer.time, o)) for name, h, o in (
        ("acceleration", host.surface_acceleration, peer.surface_acceleration),
        ("pore_pressure", at_depth(host, depth), at_depth(peer, depth)))}
    return grid, pairs, host, peer
