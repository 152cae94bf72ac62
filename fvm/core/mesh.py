"""Meshes of hexahedral and tetrahedral zones, split into tetrahedra FLAC3D-style.

A hexahedron (VTK node order: 0-3 bottom face counter-clockwise seen from above, 4-7 above them)
becomes two overlays of five tetrahedra, each overlay weighted 1/2; a tetrahedral zone is one
tetrahedron of weight 1. Coordinates in m; z is up.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

# Two overlays of five tetrahedra per hexahedron (positive volume for a right-handed VTK hex).
HEX_TETS = np.array([
    [0, 1, 2, 5], [0, 2, 3, 7], [0, 5, 7, 4], [2, 7, 5, 6], [0, 2, 7, 5],   # overlay A
    [1, 2, 3, 6], [1, 3, 0, 4], [1, 6, 4, 5], [3, 4, 6, 7], [1, 3, 4, 6],   # overlay B
])
HEX_FACES = np.array([[0, 3, 2, 1], [4, 5, 6, 7], [0, 1, 5, 4], [1, 2, 6, 5], [2, 3, 7, 6], [3, 0, 4, 7]])


def tet_volumes(nodes: np.ndarray, tets: np.ndarray) -> np.ndarray:
    x = nodes[tets]
    return np.einsum("ij,ij->i", np.cross(x[:, 1] - x[:, 0], x[:, 2] - x[:, 0]), x[:, 3] - x[:, 0]) / 6.0


@dataclass
class Mesh:
    """Nodes [nn,3] (m) and zones: ``hexes`` [nh,8] and ``tetras`` [nt,4] node indices.

    Zones are numbered hexahedra first, then tetrahedra. ``node_sets`` maps names to node index
    arrays; ``face_sets`` maps names to boundary quads/triangles [nf, 3 or 4].
    """
    nodes: np.ndarray
    hexes: np.ndarray = field(default_factory=lambda: np.zeros((0, 8), int))
    tetras: np.ndarray = field(default_factory=lambda: np.zeros((0, 4), int))
    node_sets: dict[str, np.ndarray] = field(default_factory=dict)
    face_sets: dict[str, np.ndarray] = field(default_factory=dict)

    def __post_init__(self):
        self.nodes = np.ascontiguousarray(self.nodes, dtype=float)
        self.hexes = np.asarray(self.hexes, dtype=np.int64).reshape(-1, 8)
        self.tetras = np.asarray(self.tetras, dtype=np.int64).reshape(-1, 4)
        if self.nodes.ndim != 2 or self.nodes.shape[1] != 3:
            raise ValueError(f"mesh: nodes must have shape (n, 3), got {self.nodes.shape}")
        if self.n_zones == 0:
            raise ValueError("mesh: no zones (need hexahedra or tetrahedra)")
        for name, conn in (("hexahedron", self.hexes), ("tetra", self.tetras)):
            if conn.size and (conn.min() < 0 or conn.max() >= len(self.nodes)):
                bad = np.nonzero((conn < 0).any(1) | (conn >= len(self.nodes)).any(1))[0]
                raise ValueError(f"mesh: {name} zones {bad[:10].tolist()} reference missing nodes")
        self._split()
        self._validate()

    @property
    def n_zones(self) -> int:
        return len(self.hexes) + len(self.tetras)

    @property
    def n_nodes(self) -> int:
        return len(self.nodes)

    def _split(self):
        nh = len(self.hexes)
        hex_tets = self.hexes[:, HEX_TETS].reshape(-1, 4)
        self.tets = np.vstack([hex_tets, self.tetras]).astype(np.int64)
        self.tet_zone = np.concatenate([np.repeat(np.arange(nh), 10), nh + np.arange(len(self.tetras))])
        overlay = np.tile(np.repeat([0, 1], 5), nh)
        # overlay group: tets of one overlay of one zone share the mixed volumetric strain rate
        self.tet_group = np.concatenate([2 * np.repeat(np.arange(nh), 10) + overlay,
                                         2 * nh + np.arange(len(self.tetras))])
        self.tet_weight = np.concatenate([np.full(10 * nh, 0.5), np.ones(len(self.tetras))])
        self.group_ptr = np.concatenate([[0], np.cumsum(np.bincount(self.tet_group))]).astype(np.int64)
        # nodes of each zone, tetrahedral zones padded with their first node
        pad = np.repeat(self.tetras[:, :1], 4, axis=1)
        self.zone_nodes = np.vstack([self.hexes, np.hstack([self.tetras, pad])]).astype(np.int64)

    def _validate(self):
        vol = tet_volumes(self.nodes, self.tets)
        scale = np.ptp(self.nodes, axis=0).max() or 1.0
        lengths = np.linalg.norm(self.nodes[self.tets[:, 1:]] - self.nodes[self.tets[:, :1]], axis=2).max(1)
        bad = vol <= 1e-9 * np.maximum(lengths, 1e-12 * scale) ** 3
        if bad.any():
            zones = np.unique(self.tet_zone[bad])
            raise ValueError(f"mesh: inverted or degenerate zones {zones[:20].tolist()}"
                             f"{' ...' if len(zones) > 20 else ''} (non-positive sub-tetrahedron volume)")

    def zone_volumes(self) -> np.ndarray:
        vol = tet_volumes(self.nodes, self.tets) * self.tet_weight
        return np.bincount(self.tet_zone, vol, minlength=self.n_zones)

    def zone_centroids(self) -> np.ndarray:
        conn_c = [self.nodes[self.hexes].mean(1), self.nodes[self.tetras].mean(1)]
        return np.vstack(conn_c)

    def boundary_faces(self) -> np.ndarray:
        """Quadrilateral faces (node indices) that belong to one hexahedron only."""
        faces = self.hexes[:, HEX_FACES].reshape(-1, 4)
        key = np.sort(faces, axis=1)
        _, inv, count = np.unique(key, axis=0, return_inverse=True, return_counts=True)
        return faces[count[inv.ravel()] == 1]


def box(nx: int, ny: int, nz: int, size=(1.0, 1.0, 1.0), origin=(0.0, 0.0, 0.0)) -> Mesh:
    """Structured box of nx*ny*nz hexahedra spanning ``size`` (m) from ``origin``.

    Node sets: xmin, xmax, ymin, ymax, zmin (base), zmax (surface); face sets likewise.
    """
    for name, n in (("nx", nx), ("ny", ny), ("nz", nz)):
        if int(n) != n or n < 1:
            raise ValueError(f"mesh: {name} must be a positive integer, got {n!r}")
    for name, s in zip("xyz", size):
        if not s > 0:
            raise ValueError(f"mesh: size along {name} must be > 0 m, got {s!r}")
    xs = [origin[d] + np.linspace(0.0, size[d], n + 1) for d, n in enumerate((nx, ny, nz))]
    X, Y, Z = np.meshgrid(*xs, indexing="ij")
    nodes = np.column_stack([X.ravel(), Y.ravel(), Z.ravel()])
    idx = np.arange(len(nodes)).reshape(nx + 1, ny + 1, nz + 1)
    i, j, k = np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz), indexing="ij")
    i, j, k = (a.ravel(order="F") for a in (i, j, k))  # zones numbered bottom to top (k slowest)
    corners = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (0, 0, 1), (1, 0, 1), (1, 1, 1), (0, 1, 1)]
    hexes = np.column_stack([idx[i + a, j + b, k + c] for a, b, c in corners])
    mesh = Mesh(nodes, hexes=hexes)
    lo, hi = nodes.min(0), nodes.max(0)
    tol = 1e-9 * max(size)
    faces = mesh.boundary_faces()
    for d, axis in enumerate("xyz"):
        for side, val in (("min", lo[d]), ("max", hi[d])):
            mesh.node_sets[f"{axis}{side}"] = np.nonzero(np.abs(nodes[:, d] - val) < tol)[0]
            mesh.face_sets[f"{axis}{side}"] = faces[np.all(np.abs(nodes[faces, d] - val) < tol, axis=1)]
    return mesh


def column(n_zones: int, zone_size=(1.0, 1.0, 1.0), base_elevation: float = 0.0) -> Mesh:
    """Vertical column of ``n_zones`` hexahedra stacked along z (zone 0 at the base)."""
    dx, dy, dz = zone_size
    return box(1, 1, n_zones, (dx, dy, dz * n_zones), (0.0, 0.0, base_elevation))


def stacked_column(heights, plan=(1.0, 1.0), base_elevation: float = 0.0) -> Mesh:
    """Vertical column of hexahedra of the given ``heights`` (m, bottom to top; zone 0 at the base)
    over a ``plan`` (dx, dy) in m; node and face sets as :func:`box`'s. Equal heights give
    :func:`column`'s mesh (its node coordinates bit for bit)."""
    h = np.asarray(heights, float)
    if h.ndim != 1 or h.size < 1 or np.any(~(h > 0)):
        raise ValueError(f"mesh: heights must be one or more lengths > 0 m, got {heights!r}")
    if np.all(h == h[0]):
        return column(h.size, (plan[0], plan[1], float(h[0])), base_elevation)
    mesh = box(1, 1, h.size, (plan[0], plan[1], float(h.sum())), (0.0, 0.0, base_elevation))
    levels = base_elevation + np.concatenate([[0.0], np.cumsum(h)])
    nodes = mesh.nodes.copy()
    nodes[:, 2] = levels[np.arange(len(nodes)) % (h.size + 1)]   # box's node order: k fastest
    return Mesh(nodes, hexes=mesh.hexes, node_sets=mesh.node_sets, face_sets=mesh.face_sets)


def read_mesh(path) -> Mesh:
    """Import hexahedra and tetrahedra (and point sets) from any file meshio reads."""
    import meshio
    from pathlib import Path

    if not Path(path).is_file():
        raise FileNotFoundError(f"mesh: file not found: {path}")
    try:
        m = meshio.read(path)
    except (Exception, SystemExit) as exc:  # meshio raises many types (even SystemExit) on garbage
        raise ValueError(f"mesh: cannot read {path}: {exc}") from None
    hexes = [c.data for c in m.cells if c.type == "hexahedron"]
    tetras = [c.data for c in m.cells if c.type == "tetra"]
    if not hexes and not tetras:
        kinds = sorted({c.type for c in m.cells})
        raise ValueError(f"mesh: {path} has no hexahedron or tetra cells (found {kinds})")
    mesh = Mesh(np.asarray(m.points, float)[:, :3],
                hexes=np.vstack(hexes) if hexes else np.zeros((0, 8), int),
                tetras=np.vstack(tetras) if tetras else np.zeros((0, 4), int))
    for name, ids in getattr(m, "point_sets", {}).items():
        mesh.node_sets[name] = np.asarray(ids, int)
    return mesh
