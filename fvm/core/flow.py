"""Darcy flow of pore water between zones, coupled to the explicit host through the undrained update.

Units SI; pore pressure p (Pa) positive in compression, one value per zone; z is elevation (up).

- Darcy: q = -(k / gamma_w) (grad p - rho_w g), k the hydraulic conductivity (m/s, a diagonal
  tensor k diag(anisotropy) per zone), g the model's gravity vector (m/s2, pointing down), and
  gamma_w = rho_w * GAMMA_G the unit weight that converts k to a mobility (with g = (0, 0, -g0):
  q = -(k/gamma_w) grad(p + gamma_w z), the issue's p - gamma_w z with z measured downwards).
- Storage: (1/M) dp/dt = -div q - alpha d(eps_v)/dt. With the implicit scheme this module does
  both terms (the host then skips its undrained update, :func:`fvm.core.kernels.total_stress`);
  with the explicit one it adds the -M div q part before that update.
- Discretisation: zone-centred two-point fluxes through every face two zones share,
  Q = T (p_a - p_b + rho_w g.(x_b - x_a)) from a to b, with T = A / (gamma_w (d_a/k_a + d_b/k_b)),
  d the distance from a zone centroid to the face plane and k_a = n.K_a.n; drained faces
  (:class:`Drained`) the same with the face pressure and d_a only; :class:`Inflow` a prescribed
  flux; every other face impermeable.
- Time (``scheme = "implicit"``, the default): one backward-Euler step of the storage equation per
  mechanical step, the undrained increment inside the solve, (I + dt S L) p_new = p - M alpha tr(D) dt
  - dt S c (S = M / V, L the transmissibility matrix, c the gravity, drained and inflow terms): a
  band LU (reverse Cuthill-McKee order, tridiagonal for a column) factored when dt changes. The
  fluid update seen by the mechanics then has an instantaneous modulus alpha^2 M (I + dt S L)^-1 <=
  alpha^2 M, which keeps the undrained CFL sufficient (docs/flow.md, coupled stability).
- ``scheme = "explicit"`` (a reference, not in the config): the former split, n = ceil(dt / dt_limit)
  forward-Euler sub-steps of dt / n at fixed strain, then the host's undrained increment; it diverges
  above dt / dt_limit ~ 0.8 with a soft skeleton and free sides. dt_limit = min_z V_z / (M_z sum_f T_f),
  reported by both, is the Gershgorin bound of forward Euler (Delta x^2 / (2 c) on a uniform 1-D
  grid, c = k M / gamma_w). More than ``max_substeps``: an error.

With k = 0 nothing conducts and the flow adds exactly 0.0 before the host's own undrained update:
the pore pressure is bit-identical to the undrained one (either scheme).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .boundary import face_normals_areas
from .hydro import WATER_DENSITY, Undrained
from .kernels import band_lu, darcy_substeps, implicit_pressure
from .mesh import HEX_FACES

GAMMA_G = 9.81          # m/s2: gamma_w = rho_w GAMMA_G converts conductivity (m/s) to mobility
MAX_SUBSTEPS = 1000     # explicit scheme: fluid sub-steps per mechanical step above which a run is rejected
MAX_BAND_ENTRIES = 4_000_000   # implicit scheme: band LU up to this many stored entries, sparse LU above
TET_FACES = np.array([[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]])


class SubstepError(ValueError):
    """A configuration needs more fluid sub-steps per mechanical step than allowed."""


class FlowDivergence(RuntimeError):
    """The coupled scheme diverged (non-finite pore pressure)."""


def zone_faces(mesh):
    """Faces of every zone: (nodes [nf, 3 or 4] list per kind, zone [nf] per kind)."""
    nh = len(mesh.hexes)
    quads = mesh.hexes[:, HEX_FACES].reshape(-1, 4)
    tris = mesh.tetras[:, TET_FACES].reshape(-1, 3)
    return [(quads, np.repeat(np.arange(nh), 6)), (tris, nh + np.repeat(np.arange(len(mesh.tetras)), 4))]


class Flow(Undrained):
    """Undrained Biot coupling (M in Pa, alpha) plus Darcy flow on ``mesh`` (small strain: the
    geometry of the mesh as built). ``permeability``: k in m/s, a scalar or one per zone;
    ``anisotropy``: factors on k along x, y, z. Boundary faces are impermeable unless a
    :class:`Drained` or :class:`Inflow` condition names them. ``flowing = False`` keeps the
    undrained update only; ``active = False`` (the host's equilibrium) holds the pressure.
    ``scheme``: "implicit" (default) or "explicit" (the former sub-steps, a reference)."""

    def __init__(self, mesh, biot_modulus, biot_coefficient=1.0, permeability=0.0, anisotropy=(1.0, 1.0, 1.0),
                 water_density=WATER_DENSITY, max_substeps=MAX_SUBSTEPS, scheme="implicit"):
        super().__init__(biot_modulus, biot_coefficient)
        if scheme not in ("implicit", "explicit"):
            raise ValueError(f"flow: scheme must be 'implicit' or 'explicit', got {scheme!r}")
        self.scheme = scheme
        nz = mesh.n_zones
        k = np.broadcast_to(np.asarray(permeability, float), (nz,)).copy()
        a = np.asarray(anisotropy, float)
        if np.any(~np.isfinite(k)) or np.any(k < 0):
            raise ValueError(f"water: permeability must be >= 0 m/s, got {k.min()}")
        if a.shape != (3,) or np.any(a <= 0):
            raise ValueError(f"water: permeability anisotropy must be three factors > 0, got {anisotropy!r}")
        self.permeability, self.anisotropy = k, a
        self.water_density, self.max_substeps = float(water_density), int(max_substeps)
        self.max_band_entries = MAX_BAND_ENTRIES
        self.gamma_w = self.water_density * GAMMA_G
        self.centroid = mesh.zone_centroids()
        self.volume = mesh.zone_volumes()
        self.n_zones = nz
        self._connect(mesh)
        self._boundary = {"zone": [], "T": [], "pressure": [], "offset": [], "normal": [], "area": []}
        self._source = np.zeros(nz)          # m3/s into each zone (prescribed inflow)
        self._inflow_faces = []              # (zones, face centre - centroid, m3/s) for the flux output
        self._compiled = None
        self.flowing = True                  # False: undrained only (e.g. while a load is applied)
        self._compiled_for = None
        self._dt_n = (None, 1)
        self._factors = None   # (dt, compiled arrays, shift, order, band LU, bandwidth) or (dt, compiled, shift, sparse LU)

    # -- geometry ---------------------------------------------------------------------------
    def _normal_k(self, zones, normal):
        return self.permeability[zones] * np.einsum("fi,i,fi->f", normal, self.anisotropy, normal)

    def _connect(self, mesh):
        """Interior faces (shared by two zones of the same kind) and a lookup of boundary faces."""
        a, b, T, normals, areas, centres = [], [], [], [], [], []
        self._boundary_lookup = {}
        for faces, zone in zone_faces(mesh):
            if not len(faces):
                continue
            key = np.sort(faces, axis=1)
            _, inverse, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
            inverse = inverse.ravel()
            order = np.argsort(inverse, kind="stable")
            shared = counts[inverse[order]] == 2
            pairs = order[shared].reshape(-1, 2)
            normal, area = face_normals_areas(mesh.nodes, faces[pairs[:, 0]])
            za, zb = zone[pairs[:, 0]], zone[pairs[:, 1]]
            centre = mesh.nodes[faces[pairs[:, 0]]].mean(1)
            da = np.abs(np.einsum("fi,fi->f", centre - self.centroid[za], normal))
            db = np.abs(np.einsum("fi,fi->f", centre - self.centroid[zb], normal))
            ka, kb = self._normal_k(za, normal), self._normal_k(zb, normal)
            with np.errstate(divide="ignore"):
                resistance = np.where(ka > 0, da / np.where(ka > 0, ka, 1.0), np.inf) + \
                    np.where(kb > 0, db / np.where(kb > 0, kb, 1.0), np.inf)
            a.append(za)
            b.append(zb)
            T.append(area / (self.gamma_w * resistance))
            normals.append(normal)
            areas.append(area)
            centres.append(centre)
            single = order[counts[inverse[order]] == 1]
            for f in single:
                self._boundary_lookup[tuple(key[f])] = int(zone[f])
        self.face_a = np.concatenate(a).astype(np.int64) if a else np.zeros(0, np.int64)
        self.face_b = np.concatenate(b).astype(np.int64) if b else np.zeros(0, np.int64)
        self.face_T = np.concatenate(T) if T else np.zeros(0)   # m3/(s Pa)
        self.face_normal = np.concatenate(normals) if normals else np.zeros((0, 3))
        self.face_area = np.concatenate(areas) if areas else np.zeros(0)
        self.face_centre = np.concatenate(centres) if centres else np.zeros((0, 3))
        self._order = self._band_order()

    def _band_order(self) -> np.ndarray:
        """Zone order of small bandwidth for the implicit solve (reverse Cuthill-McKee)."""
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import reverse_cuthill_mckee
        n = self.n_zones
        if not len(self.face_a):
            return np.arange(n)
        graph = coo_matrix((np.ones(len(self.face_a)), (self.face_a, self.face_b)), shape=(n, n)).tocsr()
        return np.asarray(reverse_cuthill_mckee(graph + graph.T, symmetric_mode=True), np.int64)

    def boundary_zones(self, faces) -> np.ndarray:
        """The zone of each boundary face (node indices [nf, 3 or 4]); ValueError if one is not a boundary face."""
        out = np.empty(len(faces), np.int64)
        for i, face in enumerate(np.sort(np.asarray(faces), axis=1)):
            zone = self._boundary_lookup.get(tuple(face))
            if zone is None:
                raise ValueError(f"flow: face {faces[i].tolist()} is not a boundary face of the mesh")
            out[i] = zone
        return out

    def _face_geometry(self, nodes, faces):
        faces = np.asarray(faces)
        zones = self.boundary_zones(faces)
        normal, area = face_normals_areas(nodes, faces)
        centre = nodes[faces].mean(1)
        outward = np.einsum("fi,fi->f", centre - self.centroid[zones], normal) < 0
        normal[outward] *= -1
        return zones, normal, area, centre

    def add_drained(self, nodes, faces, pressure):
        """Fixed pore pressure (Pa, a scalar or one per face) on boundary ``faces``."""
        zones, normal, area, centre = self._face_geometry(nodes, faces)
        d = np.einsum("fi,fi->f", centre - self.centroid[zones], normal)
        b = self._boundary
        b["zone"].append(zones)
        b["T"].append(area * self._normal_k(zones, normal) / (self.gamma_w * d))
        b["pressure"].append(np.broadcast_to(np.asarray(pressure, float), (len(zones),)).copy())
        b["offset"].append(centre - self.centroid[zones])
        b["normal"].append(normal)
        b["area"].append(area)
        self._compiled = None

    def add_inflow(self, nodes, faces, flux):
        """Prescribed flux (m/s, positive into the domain; a scalar or one per face) on boundary ``faces``."""
        zones, normal, area, centre = self._face_geometry(nodes, faces)
        inflow = np.broadcast_to(np.asarray(flux, float), (len(zones),)) * area   # m3/s
        np.add.at(self._source, zones, inflow)
        self._inflow_faces.append((zones, centre - self.centroid[zones], inflow))

    # -- time stepping ----------------------------------------------------------------------
    def _arrays(self, gravity):
        if self._compiled is not None and gravity is self._compiled_for:   # the model's own array: no key
            return self._compiled
        self._compiled_for = gravity
        key = tuple(np.asarray(gravity, float))
        if self._compiled is None or self._compiled[0] != key:
            g = np.asarray(key)
            b = {k: np.concatenate(v) if v else np.zeros((0, 3) if k in ("offset", "normal") else 0)
                 for k, v in self._boundary.items()}
            rho = self.water_density
            g_ab = rho * (self.centroid[self.face_b] - self.centroid[self.face_a]) @ g
            g_b = rho * b["offset"] @ g
            storage = np.broadcast_to(self.biot_modulus, (self.n_zones,)) / self.volume
            self._compiled = (key, g_ab, b["zone"].astype(np.int64), b["T"], b["pressure"], g_b, b, storage)
            self._conducts = bool(np.any(self.face_T > 0) or np.any(b["T"] > 0))
        return self._compiled

    def _factorise(self, dt, compiled):
        """(shift, order, band LU, bandwidth) of I + dt S L for the implicit step (:func:`implicit_pressure`),
        or (shift, sparse LU) when the band would hold more than MAX_BAND_ENTRIES entries."""
        _, g_ab, bz, bT, bp, bg, _, storage = compiled
        n, a, b, T = self.n_zones, self.face_a, self.face_b, self.face_T
        outflow = np.bincount(a, T, n) + np.bincount(b, T, n) + np.bincount(bz, bT, n)
        constant = (np.bincount(a, T * g_ab, n) - np.bincount(b, T * g_ab, n) + np.bincount(bz, bT * (bg - bp), n)
                    - self._source)                          # outward flux at p = 0 (m3/s)
        shift = dt * storage * constant
        order = self._order
        rank = np.empty(n, np.int64)
        rank[order] = np.arange(n)
        ra, rb = rank[a], rank[b]
        band = int(np.abs(ra - rb).max(initial=0))
        if n * (2 * band + 1) > self.max_band_entries:
            from scipy.sparse import coo_matrix
            from scipy.sparse.linalg import splu
            rows = np.concatenate([np.arange(n), a, b])
            cols = np.concatenate([np.arange(n), b, a])
            values = np.concatenate([1.0 + dt * storage * outflow, -dt * storage[a] * T, -dt * storage[b] * T])
            return shift, splu(coo_matrix((values, (rows, cols)), shape=(n, n)).tocsc())
        ab = np.zeros((n, 2 * band + 1))
        ab[rank, band] = 1.0 + dt * storage * outflow
        np.add.at(ab, (ra, band + rb - ra), -dt * storage[a] * T)
        np.add.at(ab, (rb, band + ra - rb), -dt * storage[b] * T)
        band_lu(ab, band)
        return shift, order, ab, band

    def initialize(self, pore_pressure):
        super().initialize(pore_pressure)
        self._compiled = None

    def diffusion_limit(self) -> float:
        """dt_limit (s): the largest stable fluid step, min over zones of V / (M sum T); inf without flow."""
        total = np.zeros(self.n_zones)
        np.add.at(total, self.face_a, self.face_T)
        np.add.at(total, self.face_b, self.face_T)
        for zones, T in zip(self._boundary["zone"], self._boundary["T"]):
            np.add.at(total, zones, T)
        rate = np.broadcast_to(self.biot_modulus, (self.n_zones,)) * total / self.volume
        top = rate.max(initial=0.0)
        return np.inf if top <= 0 else 1.0 / top

    def _rate_max(self) -> float:
        limit = self.diffusion_limit()
        return 0.0 if not np.isfinite(limit) else 1.0 / limit

    def substeps(self, dt: float) -> int:
        """Fluid sub-steps for a mechanical step ``dt`` (s): ceil(dt / dt_limit), at least 1;
        :class:`SubstepError` with the numbers above ``max_substeps``."""
        limit = self.diffusion_limit()
        n = 1 if not np.isfinite(limit) else max(1, int(np.ceil(dt / limit)))
        if n > self.max_substeps:
            c = np.max(self.permeability * self.anisotropy.max() * np.broadcast_to(self.biot_modulus, (self.n_zones,))
                       ) / self.gamma_w
            raise SubstepError(
                f"flow: {n} fluid sub-steps per mechanical step (dt {dt:.3e} s / diffusion limit {limit:.3e} s, "
                f"c = k M / gamma_w up to {c:.3g} m2/s) exceed {self.max_substeps}; use a coarser mesh "
                f"(the limit grows as dx^2), a lower [water] biot_modulus or permeability")
        return n

    def update(self, dt: float, gravity, strain_rate=None) -> bool:
        """The pore pressure over the mechanical step ``dt`` (s), in place. Implicit scheme with the
        zone ``strain_rate`` [nz,3,3] (1/s): the Darcy and the undrained terms in one backward-Euler
        step; returns True (the host then skips its own undrained increment). Explicit scheme, no
        strain rate, or nothing conducts (k = 0: the undrained code bit for bit): the Darcy term only,
        in sub-steps at fixed strain; returns False."""
        if not self.flowing:
            return False
        compiled = self._arrays(gravity)
        self._gravity = gravity
        if self.scheme == "implicit" and strain_rate is not None and self._conducts:
            f = self._factors
            if f is None or f[0] != dt or f[1] is not compiled:
                f = self._factors = (dt, compiled, *self._factorise(dt, compiled))
            if len(f) == 4:                                  # sparse LU (large bandwidth)
                D = strain_rate
                tr = D[:, 0, 0] + D[:, 1, 1] + D[:, 2, 2]
                rhs = self.pore_pressure - self.biot_modulus * self.biot_coefficient * tr * dt - f[2]
                self.pore_pressure[:] = f[3].solve(rhs)
                finite = bool(np.isfinite(self.pore_pressure).all())
            else:
                finite = implicit_pressure(self.pore_pressure, strain_rate, dt, self.biot_modulus,
                                           self.biot_coefficient, *f[2:])
            self._check(finite, dt, "implicit")
            return True
        if self._dt_n[0] != dt:
            self._dt_n = (dt, self.substeps(dt))
        n = self._dt_n[1]
        _, g_ab, bz, bT, bp, bg, _, storage = compiled
        finite = darcy_substeps(self.pore_pressure, self.face_a, self.face_b, self.face_T, g_ab, bz, bT, bp, bg,
                                self._source, storage, dt / n, n)
        self._check(finite, dt, f"explicit, {n} sub-steps")
        return False

    def _check(self, finite, dt, scheme):
        if not finite:
            bad = np.nonzero(~np.isfinite(self.pore_pressure))[0]
            raise FlowDivergence(
                f"flow: pore pressure not finite in zones {bad[:10].tolist()} (dt / diffusion limit "
                f"{dt * self._rate_max():.3g}, {scheme}): the coupled scheme diverged; see docs/flow.md (limits)")

    def darcy_velocity(self, gravity=None) -> np.ndarray:
        """Zone Darcy velocities q [nz,3] (m/s) of the current pore pressure: (1/V) sum_f Q_f (x_f - x_z)
        over the zone's faces with their outward fluxes Q_f (m3/s), exact for a uniform q."""
        g = getattr(self, "_gravity", np.zeros(3)) if gravity is None else gravity
        _, g_ab, bz, bT, bp, bg, b, _ = self._arrays(g)
        p = self.pore_pressure
        moment = np.zeros((self.n_zones, 3))
        if len(self.face_a):
            Q = self.face_T * (p[self.face_a] - p[self.face_b] + g_ab)   # m3/s from a to b
            np.add.at(moment, self.face_a, Q[:, None] * (self.face_centre - self.centroid[self.face_a]))
            np.add.at(moment, self.face_b, -Q[:, None] * (self.face_centre - self.centroid[self.face_b]))
        if len(bz):
            np.add.at(moment, bz, (bT * (p[bz] - bp + bg))[:, None] * b["offset"])
        for zones, offset, inflow in self._inflow_faces:
            np.add.at(moment, zones, -inflow[:, None] * offset)
        return moment / self.volume[:, None]


@dataclass
class Drained:
    """Boundary ``faces`` (node indices [nf, 3 or 4]) at a fixed pore pressure (Pa, compression
    positive; a scalar or one per face), e.g. the water table at the surface (0 Pa)."""
    faces: np.ndarray
    pressure: float = 0.0

    def apply(self, model):
        _flow_of(model).add_drained(model.x, self.faces, self.pressure)


@dataclass
class Inflow:
    """Prescribed water flux into the domain (m/s, positive inwards; scalar or per face) through boundary ``faces``."""
    faces: np.ndarray
    flux: float

    def apply(self, model):
        _flow_of(model).add_inflow(model.x, self.faces, self.flux)


def _flow_of(model) -> Flow:
    if not isinstance(model.hydro, Flow):
        raise ValueError("flow: drained or inflow faces need a Flow pore-pressure model (drainage = 'flow')")
    return model.hydro
