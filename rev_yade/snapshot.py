"""REV snapshots (issue 25): per zone and time, the YADE scene (``yade FILE.yade.gz`` opens it,
``O.load`` reads it) and a VTU of its particles and contacts for ParaView (docs/microstructure.md).

Layout under a snapshot directory: ``zone_<zzzz>/t<time>s.yade.gz``, ``zone_<zzzz>/t<time>s.vtu``
and ``zone_<zzzz>/reference.npy`` (the unwrapped sphere centres at the zone's first snapshot, m,
the origin of the displacements). The host writes the index (``fvm.io.paraview.write_snapshot_index``).

VTU: points are the sphere centres wrapped into the periodic cell, then one "ghost" point per
contact whose partner lies across the cell (the partner's image, so every contact line is its
true branch vector). Cells: one ``vertex`` per sphere, then one ``line`` per sphere-sphere contact
(walls' contacts are left out). SI units; forces on the contact's second sphere.
"""
from __future__ import annotations

import itertools
import json
import operator
from pathlib import Path

import numpy as np

from .dem import yadeenv
from .dem.structure import SLIDING_TOL, contact_table, sphere_pairs

SCENE_SUFFIX = ".yade.gz"
_XYZ = operator.itemgetter(0, 1, 2)


def zone_dir(directory, zone: int) -> Path:
    return Path(directory) / f"zone_{int(zone):04d}"


def stem(time: float) -> str:
    """File stem of a snapshot at ``time`` (s): 't0.0000s'."""
    return f"t{float(time):.4f}s"


def save_scene(rev, path) -> None:
    """The REV's scene as YADE saves it (``O.save``; ``.yade.gz``: the bytes of ``sceneToString``,
    gzipped), its metadata in the ``rev_meta`` tag as in the packing cache."""
    rev.activate()
    O = yadeenv.load().O
    O.tags["rev_meta"] = json.dumps(rev.meta)
    O.save(str(path))


def _body_vectors(rev, name: str) -> np.ndarray:
    """One state vector per sphere [n,3] (one read per body: YADE 2023.02a has no bulk accessor)."""
    bodies = yadeenv.load().O.bodies
    get = operator.attrgetter(name)
    states = [bodies[int(i)].state for i in rev.sphere_ids]
    return np.fromiter(itertools.chain.from_iterable(map(_XYZ, map(get, states))), float, 3 * len(states)).reshape(-1, 3)


def vtu_mesh(rev, reference: np.ndarray | None = None):
    """meshio.Mesh of the REV's spheres and contacts (module docstring). Point data: radius (m),
    velocity (m/s, YADE's state.vel: in a periodic cell it includes the imposed field L x),
    displacement (m, unwrapped centre minus ``reference`` [n,3], 0 without one), id (body id), ghost
    (1 on a partner's image). Cell data (vertex cells 0): normal_force and shear_force (N,
    magnitudes), normal [3] (unit, from the first sphere to the second), shear_force_vector [3]
    (N), sliding (|F_s| >= mu F_n) and rolling_limit (|M_b| >= maxRollPl F_n), 0 or 1."""
    import meshio
    rev.activate()
    O = yadeenv.load().O
    n = len(rev.sphere_ids)
    unwrapped = _body_vectors(rev, "pos")
    x = rev.positions() if rev.periodic else unwrapped
    velocity = _body_vectors(rev, "vel")
    shift = np.zeros((3, 3))
    if rev.periodic:
        shift = np.array([[O.cell.hSize[i, j] for j in range(3)] for i in range(3)])
    table = contact_table(rev)
    mask, pairs = sphere_pairs(table, rev.sphere_ids)
    branch = unwrapped[pairs[:, 1]] + table["cell"][mask] @ shift.T - unwrapped[pairs[:, 0]]
    end = x[pairs[:, 0]] + branch
    across = np.linalg.norm(end - x[pairs[:, 1]], axis=1) > 1e-9 * np.cbrt(abs(np.linalg.det(shift)) or 1.0)
    ghosts = pairs[across, 1]
    second = pairs[:, 1].copy()
    second[across] = n + np.arange(len(ghosts))
    points = np.vstack([x, end[across]])
    keep = np.r_[np.arange(n), ghosts]
    disp = unwrapped - reference if reference is not None else np.zeros_like(unwrapped)
    point_data = dict(radius=rev.radius[keep], velocity=velocity[keep], displacement=disp[keep],
                      id=rev.sphere_ids[keep].astype(float), ghost=np.r_[np.zeros(n), np.ones(len(ghosts))])
    fn_vec, fs_vec = table["fn"][mask], table["fs"][mask]
    fn, fs = np.linalg.norm(fn_vec, axis=1), np.linalg.norm(fs_vec, axis=1)
    mb = np.linalg.norm(table["mb"][mask], axis=1)
    sliding = (fn > 0) & (fs >= (1 - SLIDING_TOL) * table["mu"][mask] * fn)
    roll_cap = table["roll"][mask] * fn
    rolling = (fn > 0) & (roll_cap >= 0) & (mb >= (1 - SLIDING_TOL) * roll_cap)
    contact = dict(normal_force=fn, shear_force=fs, normal=table["normal"][mask], shear_force_vector=fs_vec,
                   sliding=sliding.astype(float), rolling_limit=rolling.astype(float))
    cell_data = {k: [np.zeros((n,) + v.shape[1:]), v] for k, v in contact.items()}
    cells = [("vertex", np.arange(n)[:, None]), ("line", np.stack([pairs[:, 0], second], axis=1))]
    return meshio.Mesh(points, cells, point_data=point_data, cell_data=cell_data)


def write(rev, directory, zone: int, time: float) -> dict:
    """Write the scene and the VTU of ``rev`` (zone ``zone``) at ``time`` (s) under ``directory``;
    the zone's first snapshot also writes its reference centres. -> dict(zone, time, scene, vtu
    (paths relative to ``directory``), particles, contacts, ghosts)."""
    import meshio
    d = zone_dir(directory, zone)
    d.mkdir(parents=True, exist_ok=True)
    ref_path = d / "reference.npy"
    rev.activate()
    if ref_path.is_file():
        reference = np.load(ref_path)
    else:
        reference = _body_vectors(rev, "pos")
        np.save(ref_path, reference)
    name = stem(time)
    save_scene(rev, d / (name + SCENE_SUFFIX))
    mesh = vtu_mesh(rev, reference)
    meshio.write(d / (name + ".vtu"), mesh)
    root = Path(directory)
    return dict(zone=int(zone), time=float(time), scene=str((d / (name + SCENE_SUFFIX)).relative_to(root)),
                vtu=str((d / (name + ".vtu")).relative_to(root)), particles=len(rev.sphere_ids),
                contacts=len(mesh.cells[1].data), ghosts=len(mesh.points) - len(rev.sphere_ids))
