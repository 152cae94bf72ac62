"""OpenSees column with ``ManzariDafalias`` (DM04): the column-level peer of the host (issue 23, item 6).

The project's column (ten 1 m zones, saturated, undrained Biot coupling with M = 2 GPa, K0 = 0.5,
constant lateral total stress on the four sides, rigid base carrying a vertical record, Rayleigh
damping) as a stack of ten 3-D bricks, one per zone. OpenSees conventions stay in this module:

- **Elements** (``Column.element``). Bricks, not quads: the host's column has the lateral pressure on
  both its x and y faces, so each zone strains like a triaxial sample (eps_xx = eps_yy free); a
  plane-strain quad would hold eps_yy = 0 and load the soil on another stress path. No ties: the four
  nodes of a level are free, as the host's are (``lateral = "pressure"``).

  - ``SSPbrick`` (default): one material point per zone at the mean strain, as the host's zone (one
    material state, fed the zone's mean strain rate), lumped mass as the host's, with the element's
    own hourglass stabilisation. The pore fluid is undrained and zone-centred as in the host: one
    massless ``bbarBrick`` per zone on the same nodes, elastic with bulk modulus M and a negligible
    shear modulus, whose stress is the excess pore pressure -M tr(eps) (B-bar: the zone's mean
    volumetric strain), i.e. dp = -M alpha d(eps_v) per zone, alpha = 1.
  - ``bbarBrick``: the same with 2x2x2 DM04 points per zone (a check of the element formulation).
  - ``brickUP`` (u-p, nodal pore pressure, permeability 0: exactly undrained; the fluid ``bulk``
    argument = M): kept as a diagnostic, not the peer. Its equal-order u-p interpolation cannot hold
    the undrained constraint zone by zone: a volumetric strain alternating from zone to zone leaves
    the nodal pressures almost unchanged, so near the base and the surface the column's zones swell
    and shrink against the skeleton only (elastic floor: bottom-zone strain 1.9 times the host's,
    p' swinging 13 % instead of 2 %). Its pore pressure is the velocity of DOF 4.
- **Excess formulation.** The hydrostatic pressure is left out of OpenSees: the body force is the
  buoyant one, (rho_sat - rho_w) g, on the saturated mass rho_sat (the material's density), and the lateral traction is
  the effective K0 sigma'_v at each face's mid-depth. The host carries the hydrostatic pressure in its
  zones and in its lateral pressure; the two balance exactly there, so the dynamic problems are the
  same (the water's weight is in the host's gravity, its pressure gradient cancels it).
- **Initial state.** Gravity (one static step) on an oedometric column: sides and pore pressures
  held, the material in its elastic stage 0 with G0 x 1e6 (as the element peer's consolidation: the
  strain stays below 1e-9, so the void ratio is the configured one) and nu = K0 / (1 + K0), which
  gives sigma'_h = K0 sigma'_v at every Gauss point. The side holds are then traded for the lateral
  tractions they carried (one more static step: nothing moves), G0 and nu are restored, stage 1 is
  set (``updateMaterialStage``; ``Elastic2Plastic`` leaves alpha on the current stress ratio, as the
  host initialises it), a static step commits the moduli, and the pore pressures are freed (brickUP)
  or the fluid bricks added (their strain is measured from the undeformed mesh: the gravity strain,
  below 1e-9 with G0 x 1e6, gives them about 1 Pa). Strains are measured from there.
- **Units.** OpenSees runs in kN, m, s, Mg (stress kPa), so that ManzariDafalias's low-p dilatancy
  factor (constants in kPa) acts as in the element peer (docs/opensees-peer.md); inputs and results
  are SI. ``unit = 1.0`` runs it in N, m, s, kg (a diagnostic: the factor, 1 / (1 + exp(7.6349 -
  7.2713 p)) on D below p = 0.05 p_at with p = p' + 0.01 p_at, is then 1, as in the project's
  DM04). The material's tolerances TolF and TolR are 1e-4 Pa in either. Material constants: the
  element peer's mapping (``opensees_dm04.params_from``), Modified Euler, elastic tangent (TanType 0).
- **Shaking.** ``UniformExcitation`` along z with the host's prepared record (``fvm.site.column.prepare_motion``);
  strains come from the relative displacements. Newmark average acceleration, Krylov-Newton to a
  displacement increment of 1e-9 m; a step that does not converge is split in halves (up to 6 times).
- **Damping.** ``region ... -rayleigh a0 0 0 a1`` on the soil elements only (not on the fluid's M,
  as in the host): a0 on the (saturated) mass, a1 on the *committed* tangent, which with TanType 0
  is the elastic stiffness of the last committed state: the host's Rayleigh (a0 on the nodal mass,
  a1 on the zone's current elastic moduli), one step behind. Not ``a0 a1 0 0`` (current tangent):
  brickUP's ``formDampingTerms`` then calls ``getTangentStiff``, whose ``formResidAndTangent``
  zeroes the element's residual vector in the middle of ``getResistingForceIncInertia``, so the
  internal forces drop out and Newton cannot converge even on an elastic column (BrickUP.cpp;
  found here with the elastic floor).

Results (:class:`ColumnResult`) are zone averages in the host's conventions: tension-positive
strain from the element's mean displacement gradient (the host's zone strain), tension-positive
effective stress averaged over the Gauss points, excess pore pressure (compression +), all SI.
"""
from __future__ import annotations

import time as _time
from dataclasses import dataclass

import numpy as np

from . import opensees_dm04 as od
from .opensees_env import opensees, quiet

GRAVITY = 9.81        # m/s2, the host's (fvm.core.model.Model default)
_STIFF_GRAVITY = 1e6  # G0 factor during the gravity step
_CORNERS = ((0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0))
# the project's p2psand.TOYOURA_DM04 in the element peer's form (od.params_from gives it; tested equal):
# DM04's Toyoura constants with p_at = 100 kPa
PROJECT_DM04 = dict(od.TOYOURA_DM04_PEER, p_at=100e3)


@dataclass(frozen=True)
class Column:
    """The saturated column: ``void_ratio`` (one value or one per zone, bottom to top), saturated and
    water densities (kg/m3), K0, Biot modulus M (Pa), Rayleigh a0 (1/s) and a1 (s), DM04 constants
    ``params`` (the element peer's dict, SI; None: the project's ``TOYOURA_DM04``). ``elastic``: the
    linear-elastic floor, DM04 held in its elastic stage 0 with each zone's G0 scaled so that its
    (constant) G is DM04's G at the geostatic p'0 (:meth:`elastic_moduli`, the host's twin)."""
    void_ratio: float | tuple = 0.76
    n_zones: int = 10
    zone: float = 1.0
    density: float = 1950.0
    water_density: float = 1000.0
    k0: float = 0.5
    biot_modulus: float = 2e9
    a0: float = 0.0
    a1: float = 0.0
    params: dict | None = None
    elastic: bool = False
    element: str = "SSPbrick"
    unit: float = 1e3      # OpenSees stress unit (Pa): kPa (kN, m, s, Mg); 1.0 (SI) is a diagnostic


    def __post_init__(self):
        if not self.density > self.water_density > 0:
            raise ValueError(f"Column: need density > water_density > 0, got {self.density}, {self.water_density}")
        if self.unit not in (1.0, 1e3):
            raise ValueError(f"Column: unit must be 1e3 (kPa) or 1.0 (Pa), got {self.unit!r}")
        if self.element not in ("bbarBrick", "SSPbrick", "brickUP"):
            raise ValueError(f"Column: element must be 'bbarBrick', 'SSPbrick' or 'brickUP', got {self.element!r}")
        if not (self.zone > 0 and self.n_zones >= 1 and self.biot_modulus >= 0 and 0 < self.k0 < 1):
            raise ValueError("Column: zone > 0 m, n_zones >= 1, biot_modulus >= 0 and 0 < k0 < 1 required")

    @property
    def height(self) -> float:
        return self.n_zones * self.zone

    def zone_depths(self) -> np.ndarray:
        """Depth of the zone centres (m), bottom zone first."""
        return self.height - (np.arange(self.n_zones) + 0.5) * self.zone

    def vertical_effective_stress(self, depth) -> np.ndarray:
        """Geostatic sigma'_v (Pa, compression +) at ``depth`` (m)."""
        return (self.density - self.water_density) * GRAVITY * np.asarray(depth, float)

    def void_ratios(self) -> np.ndarray:
        return np.broadcast_to(np.asarray(self.void_ratio, float), (self.n_zones,)).copy()

    def initial_mean_stress(self) -> np.ndarray:
        """p'0 of the zones (Pa): (1 + 2 K0) / 3 sigma'_v at the zone centres."""
        return (1 + 2 * self.k0) / 3 * self.vertical_effective_stress(self.zone_depths())

    def zone_g0(self) -> np.ndarray:
        """G0 of each zone's material: the constant's, or for the elastic floor G0 (p'0 / p_at)^1/2."""
        pk = self.dm04()
        scale = np.sqrt(self.initial_mean_stress() / pk["p_at"]) if self.elastic else np.ones(self.n_zones)
        return pk["G0"] * scale

    def elastic_moduli(self) -> tuple[np.ndarray, np.ndarray]:
        """(K, G) per zone (Pa) of the elastic floor: DM04's small-strain moduli at (e, p'0)."""
        pk, e = self.dm04(), self.void_ratios()
        g = pk["G0"] * pk["p_at"] * (2.97 - e) ** 2 / (1 + e) * np.sqrt(self.initial_mean_stress() / pk["p_at"])
        return 2 * (1 + pk["nu"]) / (3 * (1 - 2 * pk["nu"])) * g, g

    def dm04(self) -> dict:
        return dict(PROJECT_DM04 if self.params is None else self.params)


@dataclass
class ColumnResult:
    """Zone histories at the analysis times: ``strain`` and ``stress`` [n, nz, 3, 3] (tension +,
    strain from the end of the geostatic stage, effective stress in Pa), ``pore_pressure`` [n, nz]
    (excess, Pa, compression +); ``depth`` [nz] (m, zone centres, bottom first)."""
    time: np.ndarray
    strain: np.ndarray
    stress: np.ndarray
    pore_pressure: np.ndarray
    depth: np.ndarray
    wall: float = 0.0
    steps: int = 0
    cuts: int = 0
    iterations: int = 0
    hourglass_stress: np.ndarray | None = None   # host only: [n, nz] largest sub-tetrahedron hourglass stress (Pa)

    @property
    def mean_stress(self) -> np.ndarray:
        """p' [n, nz] (Pa, compression +)."""
        return -np.trace(self.stress, axis1=2, axis2=3) / 3.0


def _node(level: int, corner: int) -> int:
    return 4 * level + corner + 1


def _build(ops, c: Column):
    up = c.element == "brickUP"
    ops.wipe()
    ops.model("basic", "-ndm", 3, "-ndf", 4 if up else 3)
    for i in range(c.n_zones + 1):
        for j, (x, y) in enumerate(_CORNERS):
            ops.node(_node(i, j), x * c.zone, y * c.zone, i * c.zone)
    for j in range(4):
        ops.fix(_node(0, j), 1, 1, 1, *((0,) if up else ()))
    u = c.unit
    rho = c.density / u                                    # Mg/m3 in kPa units
    b = -GRAVITY * (c.density - c.water_density) / c.density
    pk = c.dm04()
    for e, void in enumerate(c.void_ratios()):
        # tag G0 nu e_init Mc c lambda_c e0 ksi P_atm m h0 Ch nb A0 nd z_max cz Rho IntScheme TanType JacoType TolF TolR
        ops.nDMaterial("ManzariDafalias", e + 1, pk["G0"], pk["nu"], void, pk["M"], pk["c"], pk["lambda_c"],
                       pk["e0"], pk["xi"], pk["p_at"] / u, pk["m"], pk["h0"], pk["c_h"], pk["n_b"], pk["A0"],
                       pk["n_d"], pk["z_max"], pk["c_z"], rho, od.SCHEMES["ModifiedEuler"], 0, 1, 1e-4 / u, 1e-4 / u)
    for e in range(c.n_zones):
        if up:
            ops.element("brickUP", e + 1, *_brick(e), e + 1, c.biot_modulus / u, c.water_density / u,
                        0.0, 0.0, 0.0, 0.0, 0.0, b)
        else:
            ops.element(c.element, e + 1, *_brick(e), e + 1, 0.0, 0.0, b * rho)


def _brick(e: int) -> list:
    return [_node(e + a, j) for a in (0, 1) for j in range(4)]


_FLUID = 1000   # tag offset of the pore-fluid elements and material (bbarBrick formulation)
_FLUID_NU = 0.4999999


def _add_fluid(ops, c: Column):
    """The undrained pore fluid of the bbarBrick formulation: one massless bbarBrick per zone on the
    same nodes, elastic with bulk modulus M and a shear modulus 1e-7 M / 3 (negligible: 0.2 kPa at
    M = 2 GPa), so that its stress is -M tr(eps) I, with tr(eps) the zone's mean volumetric strain
    (B-bar): the excess pore pressure M alpha (-d eps_v) per zone, as the host's."""
    young = 3 * c.biot_modulus / c.unit * (1 - 2 * _FLUID_NU)
    ops.nDMaterial("ElasticIsotropic", _FLUID, young, _FLUID_NU, 0.0)
    for e in range(c.n_zones):
        ops.element("bbarBrick", _FLUID + e + 1, *_brick(e), _FLUID)


def _lateral_loads(ops, c: Column):
    """Constant lateral tractions K0 sigma'_v(face mid-depth) on the four sides (kN), lumped a quarter
    of each face's force to each of its nodes, pointing inwards."""
    ops.timeSeries("Constant", 1)
    ops.pattern("Plain", 1, 1)
    up = c.element == "brickUP"
    sh = c.k0 * c.vertical_effective_stress(c.zone_depths()) / c.unit * c.zone * c.zone / 4.0   # per node per face
    for i in range(1, c.n_zones + 1):
        f = sh[i - 1] + (sh[i] if i < c.n_zones else 0.0)
        for j, (x, y) in enumerate(_CORNERS):
            ops.load(_node(i, j), f * (1 - 2 * x), f * (1 - 2 * y), *((0.0, 0.0) if up else (0.0,)))


def _static_step(ops):
    ops.wipeAnalysis()
    ops.constraints("Transformation")
    ops.numberer("RCM")
    ops.system("BandGeneral")
    ops.test("NormDispIncr", 1e-12, 50, 0)
    ops.algorithm("Newton")
    ops.integrator("LoadControl", 1.0)
    ops.analysis("Static")
    if ops.analyze(1) != 0:
        raise RuntimeError("OpenSees DM04 column: the geostatic step did not converge")


def _geostatic(ops, c: Column):
    """The geostatic state: gravity on an oedometric column (sides held, pore pressures held at 0,
    the materials in their elastic stage, stiffened, with nu = K0 / (1 + K0)), so sigma'_h = K0 sigma'_v
    in every Gauss point; then the side holds are traded for the lateral tractions they carried,
    the elastic constants restored and (DM04) stage 1 set, and the pore pressures freed."""
    up = c.element == "brickUP"
    nodes = [_node(i, j) for i in range(c.n_zones + 1) for j in range(4)]
    for n in nodes:
        if up:
            ops.fix(n, *((0, 0, 0, 1) if n <= 4 else (1, 1, 0, 1)))
        elif n > 4:
            ops.fix(n, 1, 1, 0)
    g0 = c.zone_g0()
    nu = c.dm04()["nu"]
    _set_elastic(ops, c, g0 * _STIFF_GRAVITY, c.k0 / (1 + c.k0), stage=0)
    _static_step(ops)
    _lateral_loads(ops, c)
    for n in nodes[4:]:
        ops.remove("sp", n, 1)
        ops.remove("sp", n, 2)
    _static_step(ops)
    _set_elastic(ops, c, g0, nu, stage=0 if c.elastic else 1)
    _static_step(ops)   # commits the restored moduli at the geostatic state
    ops.loadConst("-time", 0.0)
    if up:
        for n in nodes:
            ops.remove("sp", n, 4)
    else:
        _add_fluid(ops, c)


def _set_elastic(ops, c: Column, g0, nu: float, stage: int):
    for e in range(c.n_zones):
        tag = str(e + 1)
        ops.setParameter("-val", float(g0[e]), "-ele", e + 1, "refShearModulus", tag)
        ops.setParameter("-val", nu, "-ele", e + 1, "poissonRatio", tag)
        ops.updateMaterialStage("-material", e + 1, "-stage", stage)


def _state(ops, c: Column):
    """(displacement [levels, 4, 3] m, effective stress [nz, 3, 3] Pa tension +, pore pressure [nz] Pa)."""
    u = np.array([[ops.nodeDisp(_node(i, j))[:3] for j in range(4)] for i in range(c.n_zones + 1)])
    stress = np.array([_mean_stress(ops, e + 1, c.unit) for e in range(c.n_zones)])
    if c.element == "brickUP":
        p_nodes = np.array([[ops.nodeVel(_node(i, j), 4) for j in range(4)] for i in range(c.n_zones + 1)])
        pore = 0.5 * (p_nodes[:-1].mean(1) + p_nodes[1:].mean(1)) * c.unit
    elif ops.getEleTags().__contains__(_FLUID + 1):
        pore = np.array([-np.trace(_mean_stress(ops, _FLUID + e + 1, c.unit)) / 3 for e in range(c.n_zones)])
    else:
        pore = np.zeros(c.n_zones)
    return u, stress, pore


def _mean_stress(ops, ele: int, unit: float) -> np.ndarray:
    """The Gauss-point mean stress of an element [3, 3] (Pa, tension +)."""
    s = np.asarray(ops.eleResponse(ele, "stresses"), float).reshape(-1, 6).mean(0) * unit
    return np.array([[s[0], s[3], s[5]], [s[3], s[1], s[4]], [s[5], s[4], s[2]]])   # 11 22 33 12 23 13


def zone_strains(u: np.ndarray, zone: float) -> np.ndarray:
    """Mean small strain of each trilinear brick [nz, 3, 3] (tension +) from the corner displacements
    u [levels, 4, 3] of a column of cubes of side ``zone``: each gradient component is the mean of
    the displacement differences along the four edges parallel to it."""
    grad = np.empty((u.shape[0] - 1, 3, 3))
    grad[:, :, 2] = (u[1:] - u[:-1]).mean(1) / zone
    pair = np.concatenate([u[:-1], u[1:]], axis=1)          # [nz, 8, 3]: bottom corners, top corners
    grad[:, :, 0] = (pair[:, [1, 2, 5, 6]] - pair[:, [0, 3, 4, 7]]).mean(1) / zone
    grad[:, :, 1] = (pair[:, [3, 2, 7, 6]] - pair[:, [0, 1, 4, 5]]).mean(1) / zone
    return 0.5 * (grad + np.swapaxes(grad, 1, 2))


def geostatic_state(c: Column) -> ColumnResult:
    """The column after the geostatic stage (one row: strain 0)."""
    ops = opensees()
    with quiet():
        _build(ops, c)
        _geostatic(ops, c)
        _, stress, pore = _state(ops, c)
        ops.wipe()
    return ColumnResult(np.zeros(1), np.zeros((1, c.n_zones, 3, 3)), stress[None], pore[None], c.zone_depths())


def vertical_shaking(c: Column, motion_time, motion_acc, dt: float, duration: float | None = None,
                     every: int = 1, max_cuts: int = 6, tol: float = 1e-9, algorithm: str = "KrylovNewton") -> ColumnResult:
    """The column at geostatic rest shaken at its base along z by the acceleration history (s, m/s2),
    Newmark steps of ``dt`` (s) to ``duration`` (default: the record's), a row every ``every`` steps."""
    ops = opensees()
    t_rec, a_rec = np.asarray(motion_time, float), np.asarray(motion_acc, float)
    duration = float(t_rec[-1]) if duration is None else float(duration)
    start = _time.perf_counter()
    n = int(round(duration / dt))
    rows, cuts = [], 0
    with quiet():
        _build(ops, c)
        _geostatic(ops, c)
        u0 = _state(ops, c)[0]
        if c.a0 or c.a1:
            # on the soil only, a1 on the committed tangent (betaK breaks brickUP: module doc)
            ops.region(1, "-ele", *range(1, c.n_zones + 1), "-rayleigh", c.a0, 0.0, 0.0, c.a1)
        ops.timeSeries("Path", 2, "-time", *t_rec.tolist(), "-values", *a_rec.tolist())
        ops.pattern("UniformExcitation", 2, 3, "-accel", 2)
        ops.wipeAnalysis()
        ops.constraints("Transformation")
        ops.numberer("RCM")
        ops.system("BandGeneral")
        ops.test("NormDispIncr", tol, 40, 0)
        ops.algorithm(algorithm)
        ops.integrator("Newmark", 0.5, 0.25)
        ops.analysis("Transient")

        def record():
            u, stress, pore = _state(ops, c)
            rows.append((ops.getTime(), zone_strains(u - u0, c.zone), stress, pore))

        record()
        iterations = 0
        for k in range(1, n + 1):
            cuts += _advance(ops, dt, max_cuts)
            iterations += ops.testIter()
            if k % every == 0 or k == n:
                record()
        ops.wipe()
    time, strain, stress, pore = (np.array(a) for a in zip(*rows))
    return ColumnResult(time, strain, stress, pore, c.zone_depths(), _time.perf_counter() - start, n, cuts, iterations)


def _advance(ops, dt: float, max_cuts: int, level: int = 0) -> int:
    """One step of dt, split in halves where Newton fails; returns the number of splits."""
    if ops.analyze(1, dt) == 0:
        return 0
    if level >= max_cuts:
        raise RuntimeError(f"OpenSees DM04 column: no convergence at t = {ops.getTime():.5f} s with dt = {dt:.3g} s")
    return 1 + _advance(ops, dt / 2, max_cuts, level + 1) + _advance(ops, dt / 2, max_cuts, level + 1)


# -- the host's side of the comparison ---------------------------------------------------------------
def host_config(c: Column, record: str, pga: float = 0.8, strongest: float | None = 0.5, window=None,
                engine: str = "dm04", lateral: str = "pressure", duration: float | None = None,
                ratio: float = 0.02, frequency: float = 5.0, safety: float | None = None) -> str:
    """The TOML of the same column for the host: undrained, K0, lateral total stress constant
    (``lateral``), rigid base shaken vertically by ``record`` (its ``strongest`` s or ``window``,
    scaled to ``pga`` g), Rayleigh ``ratio`` at ``frequency`` Hz, ``safety`` the host's time-step safety
    factor (default its own, 0.9), engine ``dm04`` at the column's
    void ratio (one for the column: the host's config takes one; ``elastic``: a placeholder table,
    :func:`host_column` gets the floor's moduli)."""
    if np.ptp(c.void_ratios()) > 0:
        raise ValueError("host_config: the host's [material] takes one void ratio for the column")
    material = ('shear_modulus = 1e7\npoisson = 0.05' if engine == "elastic"
                else f"void_ratio = {float(c.void_ratios()[0])}")
    span = (f"window = {list(window)}" if window is not None else f"strongest = {strongest}" if strongest else "")
    run = (f"duration = {duration}\n" if duration is not None else "") + (
        f"time_step_safety = {safety}\n" if safety is not None else "")
    return f"""
[run]
engine = "{engine}"
{run}[mesh]
kind = "column"
zones = {c.n_zones}
zone_size = [{c.zone}, {c.zone}, {c.zone}]
[soil]
density = {c.density}
k0 = {c.k0}
[material]
{material}
[water]
table = {c.height}
biot_modulus = {c.biot_modulus}
biot_coefficient = 1.0
density = {c.water_density}
[motion]
file = "{record}"
pga = {pga}
{span}
direction = "z"
[boundary]
base = "rigid"
lateral = "{lateral}"
[damping]
kind = "rayleigh"
ratio = {ratio}
frequency = {frequency}
"""


def parse_config(text: str):
    import tomllib

    from fvm.spec import config
    return config.parse(tomllib.loads(text))


def host_column(cfg, material=None, every: int = 1, hourglass: bool = True) -> ColumnResult:
    """Run the host's column of a parsed config (``material``: a stand-in for the engine's, e.g. the
    elastic floor's ``LinearElastic``): geostatic equilibrium, then the motion to the config's
    duration (default: the motion's); zone strain, effective stress and excess pore pressure every
    ``every`` steps at the state time, and ``hourglass_stress`` [n, nz], the largest |component| of
    the zone's sub-tetrahedra's hourglass stresses (``Model.tet_stress``, Pa). ``hourglass=False``
    runs the host without them (a diagnostic: the zones' sub-zone modes are then free)."""
    from fvm.app.run import DT_REFRESH_STEPS
    from fvm.site.column import attach_base_motion, build_model, prepare_motion
    start = _time.perf_counter()
    model = build_model(cfg, material=material)
    model.hourglass = hourglass
    model.solve_equilibrium(cfg.equilibrium.ratio, cfg.equilibrium.max_steps)
    motion = prepare_motion(cfg)
    attach_base_motion(model, motion, cfg)
    until = motion.duration if cfg.duration is None else min(cfg.duration, motion.duration)
    p0 = model.pore_pressure().copy()
    tets = np.argsort(model.mesh.tet_zone, kind="stable")
    bounds = np.searchsorted(model.mesh.tet_zone[tets], np.arange(model.mesh.n_zones))

    def row(m):
        hg = np.maximum.reduceat(np.abs(m.tet_stress[tets]).reshape(len(tets), 9).max(1), bounds)
        return m.state_time(), m.strain.copy(), m.effective_stress.copy(), m.pore_pressure() - p0, hg

    rows = [row(model)]

    def record(m):
        if m.n_steps % every == 0:
            rows.append(row(m))

    model.run(until, record, dt_refresh=DT_REFRESH_STEPS)
    time, strain, stress, pore, hg = (np.array(a) for a in zip(*rows))
    surface = float(model.mesh.nodes[:, 2].max())
    return ColumnResult(time, strain, stress, pore, surface - model.mesh.zone_centroids()[:, 2],
                        _time.perf_counter() - start, model.n_steps, hourglass_stress=hg)


# -- measures -----------------------------------------------------------------------------------------
PICKS = {"bottom": 0, "middle": 5, "top": 9}   # zones 0, n // 2, n - 1 of the ten (fvm.io.report.zone_picks)


def axial_strain(r: ColumnResult) -> np.ndarray:
    """eps_a [n, nz] (shortening +)."""
    return -r.strain[:, :, 2, 2]


def shear_strain(r: ColumnResult) -> np.ndarray:
    """gamma [n, nz]: the largest engineering shear strain, eps_max - eps_min (principal values);
    |eps_zz - eps_xx| for this column's axisymmetric strain (the measure the issue quotes: 1.5 eps_a
    at constant volume)."""
    strain = np.where(np.isfinite(r.strain), r.strain, 0.0)
    w = np.linalg.eigvalsh(strain)
    return np.where(np.isfinite(r.strain).all((-2, -1)), w[..., -1] - w[..., 0], np.nan)


def on_grid(r: ColumnResult, grid) -> dict:
    """p'/p'0, eps_a, gamma and the excess pore pressure [len(grid), nz] interpolated onto ``grid`` (s)."""
    p = r.mean_stress
    fields = {"p_ratio": p / p[0], "eps_a": axial_strain(r), "gamma": shear_strain(r), "pore_pressure": r.pore_pressure}
    return {k: np.stack([np.interp(grid, r.time, v[:, z]) for z in range(v.shape[1])], axis=1) for k, v in fields.items()}


def nrmse(reference, other, scale=None) -> float:
    """RMS of the difference over ``scale`` (default: the peak |reference|)."""
    reference, other = np.asarray(reference, float), np.asarray(other, float)
    scale = np.abs(reference).max() if scale is None else scale
    return float(np.sqrt(np.mean((other - reference) ** 2)) / scale)


def compare(host: ColumnResult, peer: ColumnResult, dt: float = 0.005) -> dict:
    """Per picked zone: NRMSE of p'/p'0 (over 1, the initial value), of eps_a and of the excess pore
    pressure (over the peer's peak), host/peer ratios of max |eps_a|, max gamma and min p'/p'0; on a
    ``dt`` grid over the common time span."""
    t_end = min(host.time[-1], peer.time[-1])
    grid = np.arange(0.0, t_end + 1e-9, dt)
    h, o = on_grid(host, grid), on_grid(peer, grid)
    out = {}
    for name, z in PICKS.items():
        out[name] = dict(
            p_nrmse=nrmse(o["p_ratio"][:, z], h["p_ratio"][:, z], scale=1.0),
            eps_a_nrmse=nrmse(o["eps_a"][:, z], h["eps_a"][:, z]),
            pore_nrmse=nrmse(o["pore_pressure"][:, z], h["pore_pressure"][:, z]),
            eps_a_max=(float(np.abs(h["eps_a"][:, z]).max()), float(np.abs(o["eps_a"][:, z]).max())),
            gamma_max=(float(h["gamma"][:, z].max()), float(o["gamma"][:, z].max())),
            p_min=(float(h["p_ratio"][:, z].min()), float(o["p_ratio"][:, z].min())))
        for k in ("eps_a_max", "gamma_max"):
            out[name][k.replace("max", "ratio")] = out[name][k][0] / out[name][k][1]
    return out
