"""Packing structure away from the boundaries: the void ratio inside a sub-box of a REV, so that a
wall-bounded REV (looser next to its walls) can be compared with a periodic one on its interior."""
from __future__ import annotations

import itertools
import operator

import numpy as np
from scipy.spatial import cKDTree


def solid_fraction_in_box(centres: np.ndarray, radii: np.ndarray, lo, hi, points_per_axis: int = 60,
                          seed: int = 0) -> float:
    """Fraction of the box [lo, hi] (m) covered by spheres (centres [n,3] m, radii [n] m), sampled at
    points_per_axis^3 points, one drawn at random in each cell of a regular grid (no aliasing with
    a regular packing; fixed seed, so repeatable). Spheres are taken as they lie: no periodic images.

    A point x is in some sphere iff min_i |x - c_i|^2 - r_i^2 < 0; with c_i lifted to 4-D as
    (c_i, sqrt(R^2 - r_i^2)), R = max r_i, that is one nearest-neighbour query: min distance^2 < R^2."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    if np.any(hi <= lo):
        raise ValueError(f"solid_fraction_in_box: empty box lo={lo} hi={hi}")
    radii = np.asarray(radii, float)
    n = points_per_axis
    cells = np.stack(np.meshgrid(*[np.arange(n)] * 3, indexing="ij"), axis=-1).reshape(-1, 3)
    frac = (cells + np.random.default_rng(seed).random(cells.shape)) / n
    points = np.hstack([lo + frac * (hi - lo), np.zeros((len(frac), 1))])
    r_max = radii.max()
    lifted = np.hstack([np.asarray(centres, float), np.sqrt(r_max ** 2 - radii ** 2)[:, None]])
    dist, _ = cKDTree(lifted).query(points, k=1)
    return float(np.mean(dist < r_max))


def interior_void_ratio(rev, margin: float, points_per_axis: int = 60) -> float:
    """Void ratio of the REV's box shrunk by ``margin`` (m) on every side (periodic: the unwrapped
    centres in the cell's box, images added so spheres across the faces count)."""
    x0, _, h = rev.centre_volume()
    shear = np.abs(h - np.diag(np.diag(h))).max() / np.diag(h).min()
    if shear > 1e-3:
        raise ValueError(f"interior_void_ratio: needs an orthogonal box (cell shear {shear:.2g} > 1e-3)")
    side = np.diag(h)
    lo, hi = x0 - side / 2 + margin, x0 + side / 2 - margin
    centres, radii = rev.positions(), rev.radius
    if rev.periodic:      # the 27 images: a sphere cut by a face is counted on both sides
        shifts = np.array(np.meshgrid(*[[-1, 0, 1]] * 3, indexing="ij")).reshape(3, -1).T * side
        centres = (centres[None] + shifts[:, None]).reshape(-1, 3)
        radii = np.tile(radii, len(shifts))
    phi = solid_fraction_in_box(centres, radii, lo, hi, points_per_axis)
    return (1.0 - phi) / phi


def coordination(pairs: np.ndarray, n: int) -> tuple[float, float]:
    """Mechanical coordination and rattler fraction of n spheres joined by force-carrying contacts
    pairs [c,2] (sphere indices 0..n-1): rattlers (fewer than 2 contacts) are removed repeatedly,
    as each removal can leave a neighbour with fewer than 2. -> (2 C / N over the rest, rattlers / n)."""
    pairs = np.asarray(pairs, int).reshape(-1, 2)
    alive = np.ones(n, bool)
    while True:
        keep = alive[pairs[:, 0]] & alive[pairs[:, 1]]
        counts = np.bincount(pairs[keep].ravel(), minlength=n)
        rattlers = alive & (counts < 2)
        if not rattlers.any():
            break
        alive &= ~rattlers
    carried = int(keep.sum())
    return (2.0 * carried / alive.sum() if alive.any() else 0.0), float(1.0 - alive.mean())


def contact_structure(rev) -> dict:
    """Sphere-sphere contact network of a REV: mechanical coordination (rattlers excluded), rattler
    fraction, and mobilised friction mean |F_s| / (mu F_n) over contacts with F_n > 0."""
    from . import yadeenv
    rev.activate()
    O = yadeenv.load().O
    index = {int(b): k for k, b in enumerate(rev.sphere_ids)}
    pairs, ratio = [], []
    for i in O.interactions:
        if not (i.isReal and i.id1 in index and i.id2 in index):
            continue
        fn = float(i.phys.normalForce.norm())
        if fn <= 0:
            continue
        pairs.append((index[i.id1], index[i.id2]))
        ratio.append(float(i.phys.shearForce.norm()) / (float(i.phys.tangensOfFrictionAngle) * fn))
    z, rattlers = coordination(np.array(pairs), len(index))
    return {"coordination": z, "rattler_fraction": rattlers, "mobilised_friction": float(np.mean(ratio)),
            "contacts": len(pairs)}


def contact_normals(rev) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sphere-sphere contacts carrying a normal force: unit normals [c,3], normal force magnitudes
    [c] (N), branch lengths [c] (m, centre to centre)."""
    from . import yadeenv
    rev.activate()
    O = yadeenv.load().O
    spheres = set(rev.sphere_ids.tolist())
    h = np.array(O.cell.hSize) if O.periodic else np.zeros((3, 3))
    rows = [(*i.geom.normal, i.phys.normalForce.norm(), *(O.bodies[i.id2].state.pos - O.bodies[i.id1].state.pos),
             *i.cellDist) for i in O.interactions if i.isReal and i.id1 in spheres and i.id2 in spheres]
    rows = np.array([r for r in rows if r[3] > 0], float).reshape(-1, 10)
    # branch vector x2 - x1 + H cellDist (penetrationDepth is unset until a scene's first step)
    branch = rows[:, 4:7] + rows[:, 7:10] @ h.T
    return rows[:, :3], rows[:, 3], np.linalg.norm(branch, axis=1)


def fabric(rev) -> dict:
    """Contact-normal fabric of a REV (force-carrying sphere-sphere contacts): F = <n n> (trace 1),
    the force-weighted <f n n> / <f>, their deviatoric invariants sqrt(3/2) |dev F| (0: isotropic),
    the share of contacts within 45 degrees of the horizontal plane, and how the lateral stress is
    carried: the fewest contacts whose share (f l (n_x^2 + n_y^2) / 2) makes half of the sum, as a
    fraction of all contacts, and their mean |n_z|."""
    n, f, l = contact_normals(rev)
    out = dict(contacts=len(f))
    if not len(f):
        return out
    nn = np.einsum("ci,cj->cij", n, n)
    F = nn.mean(axis=0)
    Fw = np.einsum("c,cij->ij", f, nn) / f.sum()
    lateral = f * l * (n[:, 0] ** 2 + n[:, 1] ** 2) / 2
    order = np.argsort(lateral)[::-1]
    half = int(np.searchsorted(np.cumsum(lateral[order]), 0.5 * lateral.sum())) + 1
    return dict(out, fabric=F.tolist(), fabric_weighted=Fw.tolist(), anisotropy=deviatoric_invariant(F),
                anisotropy_weighted=deviatoric_invariant(Fw),
                horizontal_share=float(np.mean(np.abs(n[:, 2]) < np.sqrt(0.5))),
                lateral_half_carriers=half / len(f), lateral_carriers_nz=float(np.abs(n[order[:half], 2]).mean()))


# ---- microstructure of the contact network (issue 25; definitions, signs, units: docs/microstructure.md) ----
SLIDING_TOL = 1e-9   # a contact slides (rolls) at |F_s| >= (1 - SLIDING_TOL) mu F_n: YADE caps |F_s| at mu F_n (and
                     # |M_b| at maxRollPl F_n) by a rescaling that lands on the cap within round-off
_XYZ = operator.itemgetter(0, 1, 2)


def _vectors(objs: list, name: str) -> np.ndarray:
    get = operator.attrgetter(name)
    return np.fromiter(itertools.chain.from_iterable(map(_XYZ, map(get, objs))), float, 3 * len(objs)).reshape(-1, 3)


def _scalars(objs: list, name: str, dtype=float) -> np.ndarray:
    return np.fromiter(map(operator.attrgetter(name), objs), dtype, len(objs))


def contact_table(rev) -> dict:
    """Every real interaction of a REV in one pass, as arrays over contacts c (YADE 2023.02a has no
    bulk accessor of interactions: each field is one boost.python read per contact, chained at C
    level into numpy, with no Python loop body). ``id1``, ``id2`` body ids; ``normal`` [c,3] unit,
    from 1 to 2; ``fn``, ``fs`` [c,3] normal and shear force on body 2 (N; ``fn`` along ``normal``
    in compression); ``mb`` [c,3] bending moment on body 2 (N m); ``kn``, ``ks`` (N/m), ``kr``
    (N m/rad); ``mu`` = tan(phi); ``roll`` = maxRollPl (m; the rolling cap is roll |F_n|);
    ``cell`` [c,3] the periodic image of body 2 (int). Rows sorted by (id1, id2): a scene saved and
    loaded again (its interactions then in id order, rev_yade.dem.scene.load_bytes) gives the same table."""
    from . import yadeenv
    rev.activate()
    real = [i for i in yadeenv.load().O.interactions if i.isReal]
    phys, geom = [i.phys for i in real], [i.geom for i in real]
    out = dict(id1=_scalars(real, "id1", int), id2=_scalars(real, "id2", int), normal=_vectors(geom, "normal"),
               fn=_vectors(phys, "normalForce"), fs=_vectors(phys, "shearForce"), mb=_vectors(phys, "moment_bending"),
               kn=_scalars(phys, "kn"), ks=_scalars(phys, "ks"), kr=_scalars(phys, "kr"),
               mu=_scalars(phys, "tangensOfFrictionAngle"), roll=_scalars(phys, "maxRollPl"))
    out["cell"] = _vectors(real, "cellDist").astype(int)
    order = np.lexsort((out["id2"], out["id1"]))   # by ids: the same table whatever the container's order
    return {k: v[order] for k, v in out.items()}


def sphere_pairs(table: dict, sphere_ids) -> tuple[np.ndarray, np.ndarray]:
    """(mask [c] of the sphere-sphere contacts, their sphere indices [k,2] into ``sphere_ids``)."""
    sphere_ids = np.asarray(sphere_ids, int)
    top = int(max(sphere_ids.max(initial=-1), table["id1"].max(initial=-1), table["id2"].max(initial=-1)))
    index = np.full(top + 1, -1)
    index[sphere_ids] = np.arange(len(sphere_ids))
    a, b = index[table["id1"]], index[table["id2"]]
    mask = (a >= 0) & (b >= 0)
    return mask, np.stack([a[mask], b[mask]], axis=1)


def deviatoric_invariant(a: np.ndarray) -> float:
    """sqrt(3/2) |dev a| (0 for an isotropic tensor; a fabric with every normal along one axis: 1)."""
    return float(np.sqrt(1.5) * np.linalg.norm(a - np.trace(a) / 3 * np.eye(3)))


def network_measures(table: dict, sphere_ids) -> dict:
    """Contact-network measures of ``contact_table`` over the spheres ``sphere_ids`` (walls left
    out except in ``energy_elastic``). Force-carrying contacts: sphere-sphere with F_n > 0.

    coordination_mechanical  2 C_m / N_m over the spheres left after removing rattlers (fewer than
                             2 force-carrying contacts, repeatedly: ``coordination``) (-)
    rattler_fraction         rattlers / N (-)
    fabric [3,3]             F = <n (x) n> over force-carrying contacts (trace 1, -)
    fabric_weighted [3,3]    <F_n n (x) n> / <F_n> (trace 1, -)
    fabric_anisotropy, fabric_weighted_anisotropy   sqrt(3/2) |dev F| (-)
    sliding_fraction         share of force-carrying contacts with |F_s| >= mu F_n (-)
    rolling_fraction         share with |M_b| >= maxRollPl F_n, the rolling limit (-)
    normal_force_mean, normal_force_p90   mean and 90th percentile (linear interpolation) of F_n (N)
    energy_elastic           1/2 sum (F_n^2/kn + |F_s|^2/ks + |M_b|^2/kr) over every real contact,
                             walls included (J; no twist: ktw = 0 here)
    Empty network: coordination 0, the fabric and force measures NaN."""
    n_spheres = len(sphere_ids)
    pp, pairs = sphere_pairs(table, sphere_ids)
    fn_all = np.linalg.norm(table["fn"], axis=1)
    kr = table["kr"]
    bend = np.where(kr > 0, np.einsum("ci,ci->c", table["mb"], table["mb"]) / np.where(kr > 0, kr, 1.0), 0.0)
    elastic = 0.5 * float(np.sum(fn_all ** 2 / table["kn"] + np.einsum("ci,ci->c", table["fs"], table["fs"]) / table["ks"]
                                 + bend))
    carrying = fn_all[pp] > 0
    fn, n = fn_all[pp][carrying], table["normal"][pp][carrying]
    z, rattlers = coordination(pairs[carrying], n_spheres)
    out = dict(coordination_mechanical=z, rattler_fraction=rattlers, energy_elastic=elastic)
    nan3 = np.full((3, 3), np.nan)
    if not len(fn):
        return dict(out, fabric=nan3, fabric_weighted=nan3, fabric_anisotropy=np.nan, fabric_weighted_anisotropy=np.nan,
                    sliding_fraction=np.nan, rolling_fraction=np.nan, normal_force_mean=np.nan, normal_force_p90=np.nan)
    nn = np.einsum("ci,cj->cij", n, n)
    fabric_, weighted = nn.mean(axis=0), np.einsum("c,cij->ij", fn, nn) / fn.sum()
    fs = np.linalg.norm(table["fs"][pp][carrying], axis=1)
    mb = np.linalg.norm(table["mb"][pp][carrying], axis=1)
    cap_s, cap_r = table["mu"][pp][carrying] * fn, table["roll"][pp][carrying] * fn
    return dict(out, fabric=fabric_, fabric_weighted=weighted, fabric_anisotropy=deviatoric_invariant(fabric_),
                fabric_weighted_anisotropy=deviatoric_invariant(weighted),
                sliding_fraction=float(np.mean(fs >= (1 - SLIDING_TOL) * cap_s)),
                rolling_fraction=float(np.mean((cap_r >= 0) & (mb >= (1 - SLIDING_TOL) * cap_r))),
                normal_force_mean=float(fn.mean()), normal_force_p90=float(np.percentile(fn, 90)))
