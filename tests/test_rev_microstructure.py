"""REV microstructure (issue 25): fabric and coordination of hand-built packings, the energy budget,
snapshots (YADE scene and VTU), the yade-launched pool. docs/microstructure.md."""
import gzip
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from rev_yade import Pool, testing
from rev_yade.dem.scene import Rev, engines, materials
from rev_yade.dem.structure import contact_table, network_measures

pytestmark = pytest.mark.yade
ROOT = Path(__file__).resolve().parents[1]


def hand_built(centres, radius, cell=None, velocities=(), spins=()):
    """A REV of equal spheres at ``centres`` (m) in a periodic cell (edge lengths ``cell``) or in no
    box, fixed (they move only with the velocities given), after one DEM step (contacts made)."""
    from rev_yade.dem import yadeenv
    y = yadeenv.load()
    cfg = testing.test_config()
    rev = Rev._fresh(cfg)
    O = y.O
    grain, _ = materials(cfg)
    O.materials.append(grain)
    if cell is not None:
        O.periodic = True
        O.cell.hSize = y.Matrix3(cell[0], 0, 0, 0, cell[1], 0, 0, 0, cell[2])
    for k, c in enumerate(centres):
        b = y.utils.sphere(tuple(float(v) for v in c), radius, material=grain, fixed=True)
        O.bodies.append(b)
    for k, v in velocities:
        O.bodies[k].state.vel = y.Vector3(*v)
    for k, w in spins:
        O.bodies[k].state.angVel = y.Vector3(*w)
    O.engines = engines(cfg, 0.0)
    O.dt = 1e-7
    rev.meta = dict(wall_ids=[], dt_crit=O.dt, d50=2 * radius)
    rev._cache_bodies()
    O.step()
    return rev, y


def test_fabric_and_coordination_of_a_cubic_lattice_exactly():
    """Simple cubic lattice, 4^3 spheres of radius r, periodic, overlaps dx (x, y) and dz > dx (z):
    Z = 6 geometric and mechanical, no rattler, F = I/3, <f n n>/<f> = diag(fx, fx, fz)/(2 fx + fz),
    F_n = kn d with kn = young r (YADE, equal radii), mean and p90 of F_n, elastic energy; YADE's own
    utils.fabricTensor agrees."""
    r, dx, dz, n = 1e-3, 2e-6, 6e-6, 4
    ax, az = 2 * r - dx, 2 * r - dz
    idx = np.array(np.meshgrid(*[np.arange(n)] * 3, indexing="ij")).reshape(3, -1).T
    rev, y = hand_built(idx * [ax, ax, az] + [ax / 2, ax / 2, az / 2], r, cell=(n * ax, n * ax, n * az))
    m = network_measures(contact_table(rev), rev.sphere_ids)
    kn = y.O.materials[0].young * r
    fx, fz = kn * dx, kn * dz
    assert rev.measure()["coordination"] == 6.0   # zones/coordination: geometric, 2 C / N
    assert m["coordination_mechanical"] == 6.0 and m["rattler_fraction"] == 0.0
    np.testing.assert_allclose(m["fabric"], np.eye(3) / 3, rtol=0, atol=1e-15)
    assert m["fabric_anisotropy"] < 1e-15
    np.testing.assert_allclose(m["fabric_weighted"], np.diag([fx, fx, fz]) / (2 * fx + fz), rtol=1e-9, atol=1e-15)
    assert m["normal_force_mean"] == pytest.approx((2 * fx + fz) / 3, rel=1e-9)
    assert m["normal_force_p90"] == pytest.approx(fz, rel=1e-9)
    assert m["sliding_fraction"] == 0.0 and m["rolling_fraction"] == 0.0
    assert m["energy_elastic"] == pytest.approx(n ** 3 * (fx ** 2 + fz ** 2 / 2) / kn, rel=1e-9)
    np.testing.assert_allclose(np.array(y.utils.fabricTensor()[0]), m["fabric"], atol=1e-15)


@pytest.mark.parametrize("case", ["at rest", "sliding", "rolling"])
def test_two_sphere_contact_fabric_coordination_and_limits_exactly(case):
    """Two spheres touching along n = (1, 2, 2)/3: F = <f n n>/<f> = n n (anisotropy 1), Z = 2 x 1/2 = 1
    geometric, 0 mechanical (both have 1 contact: rattlers). Moved apart tangentially the contact
    slides (|F_s| = mu F_n); spun in opposite senses it rolls without sliding (|M_b| = maxRollPl F_n)."""
    r, d = 1e-3, 1e-6
    nrm = np.array([1.0, 2.0, 2.0]) / 3
    tangent, axis = np.array([2.0, -1.0, 0.0]) / np.sqrt(5), np.cross(nrm, np.array([2.0, -1.0, 0.0]) / np.sqrt(5))
    moves = {"at rest": ((), ()), "sliding": (((1, 1.0 * tangent),), ()),
             "rolling": ((), ((0, 500.0 * axis), (1, -500.0 * axis)))}[case]
    rev, y = hand_built([np.zeros(3), (2 * r - d) * nrm], r, None, *moves)
    for _ in range(200 if case != "at rest" else 0):
        y.O.step()
    m = network_measures(contact_table(rev), rev.sphere_ids)
    if case != "at rest":   # moved: YADE's normal (of the step's start) follows the centres
        now = contact_table(rev)["normal"][0]
        assert np.linalg.norm(now - nrm) < 0.05
        nrm = now
    np.testing.assert_allclose(m["fabric"], np.outer(nrm, nrm), atol=1e-15)
    np.testing.assert_allclose(m["fabric_weighted"], np.outer(nrm, nrm), atol=1e-15)
    assert m["fabric_anisotropy"] == pytest.approx(1.0, abs=1e-14)
    assert 2.0 * len(contact_table(rev)["id1"]) / 2 == 1.0   # geometric: 2 C / N
    assert m["coordination_mechanical"] == 0.0 and m["rattler_fraction"] == 1.0
    assert (m["sliding_fraction"], m["rolling_fraction"]) == {"at rest": (0.0, 0.0), "sliding": (1.0, 0.0),
                                                              "rolling": (0.0, 1.0)}[case]
    if case == "at rest":
        assert m["normal_force_mean"] == pytest.approx(y.O.materials[0].young * r * d, rel=1e-9)


@pytest.fixture(scope="module")
def packing_bytes():
    rev, _ = testing.packing("periodic", testing.ISO)
    return rev.cfg, rev.to_bytes()


@pytest.mark.parametrize("damping", [0.0, 0.6])
def test_energy_tracking_changes_nothing_and_the_budget_closes(packing_bytes, damping):
    """Two copies of the 100 kPa test REV, one with its energy budget on, through 40 macro steps of
    100 DEM steps of cyclic straining (two cycles, shear and compression, up to 1.2e-4): the same
    stress and positions bit for bit; and work_input = delta(elastic) + delta(kinetic) + friction +
    rolling + damping dissipation within 1 % of the gross input work sum |dW| (docs/microstructure.md
    derives the tolerance; measured 0.3-0.4 % at this loading, 1.4 % at 400 DEM steps a cycle)."""
    cfg, data = packing_bytes
    off, on = Rev.from_bytes(cfg, data, damping=damping), Rev.from_bytes(cfg, data, damping=damping)
    on.track_energy()
    first = dict(on.microstructure(), kinetic=on.measure()["kinetic_energy"])
    dt = 100 * on.meta["dt_crit"]
    pattern, gross = np.array([[0.5, 0, 0.3], [0, 0.5, 0], [0.1, 0, -1.0]]), 0.0
    for k in range(40):
        grad = np.sin(np.pi * k / 10) * pattern
        off.step(grad, dt)
        w = on.meta["work_input"]
        on.step(grad, dt)
        gross += abs(on.meta["work_input"] - w)
    assert np.array_equal(off.last["stress"], on.last["stress"])
    assert np.array_equal(off.positions(), on.positions())
    last = dict(on.microstructure(), kinetic=on.last["kinetic_energy"])
    dissipated = sum(last[k] for k in ("dissipation_friction", "dissipation_rolling", "dissipation_damping"))
    assert last["dissipation_friction"] > 0 and last["dissipation_rolling"] > 0
    assert (last["dissipation_damping"] > 0) == (damping > 0)
    residual = (last["work_input"] - (last["energy_elastic"] - first["energy_elastic"])
                - (last["kinetic"] - first["kinetic"]) - dissipated)
    assert abs(residual) <= 0.01 * gross, (residual, gross, last)


def _vtu_arrays(path):
    import meshio
    m = meshio.read(path)
    return m, {"points": m.points, **{f"p_{k}": v for k, v in m.point_data.items()},
               **{f"c_{k}": np.concatenate(v) for k, v in m.cell_data.items()},
               **{f"cells_{c.type}": c.data for c in m.cells}}


def test_snapshot_loads_into_yade_and_is_rewritten_identically(packing_bytes, tmp_path):
    """A snapshot of a strained REV: the scene loaded back (O.load) and snapshotted again gives the
    same VTU array for array and the same particles and contacts; the scene's bytes are stable from
    the first reload on (YADE re-serialises a loaded scene more compactly: collider state); the VTU
    has one vertex per sphere, one line per sphere-sphere contact (branch lengths r1 + r2 - overlap)
    and one ghost point per partner across the cell; and `yade` itself opens the file."""
    from rev_yade import snapshot
    from rev_yade.dem import yadeenv
    cfg, data = packing_bytes
    rev = Rev.from_bytes(cfg, data)
    rev.step(np.diag([0.5, 0.5, -1.0]) * 20.0, 50 * rev.meta["dt_crit"])
    first = snapshot.write(rev, tmp_path / "a", 7, 0.25)
    O = yadeenv.load().O
    again = Rev._fresh(cfg)
    O.load(str(tmp_path / "a" / first["scene"]))
    again.load_bytes(O.sceneToString())           # the REV's own checks (engines) on the loaded scene
    second = snapshot.write(again, tmp_path / "b", 7, 0.25)
    m1, a1 = _vtu_arrays(tmp_path / "a" / first["vtu"])
    _, a2 = _vtu_arrays(tmp_path / "b" / second["vtu"])
    assert a1.keys() == a2.keys() and all(np.array_equal(a1[k], a2[k]) for k in a1)
    t1, t2 = contact_table(rev), contact_table(again)
    assert all(np.array_equal(t1[k], t2[k]) for k in t1)
    third = Rev._fresh(cfg)
    O.load(str(tmp_path / "b" / second["scene"]))
    third.load_bytes(O.sceneToString())
    snapshot.write(third, tmp_path / "c", 7, 0.25)
    read = lambda p: gzip.decompress(p.read_bytes())  # noqa: E731
    assert read(tmp_path / "c" / second["scene"]) == read(tmp_path / "b" / second["scene"])
    table = contact_table(rev)
    n_pp = int(np.sum(np.isin(table["id1"], rev.sphere_ids) & np.isin(table["id2"], rev.sphere_ids)))
    assert (first["particles"], first["contacts"]) == (len(rev.sphere_ids), n_pp)
    assert len(m1.cells_dict["vertex"]) == len(rev.sphere_ids) and len(m1.cells_dict["line"]) == n_pp
    assert len(m1.points) == len(rev.sphere_ids) + first["ghosts"] and m1.point_data["ghost"].sum() == first["ghosts"]
    assert len(m1.cell_data["normal_force"][1]) == n_pp and np.all(m1.cell_data["normal_force"][1] > 0)
    lines = m1.cells_dict["line"]
    length = np.linalg.norm(m1.points[lines[:, 0]] - m1.points[lines[:, 1]], axis=1)
    reach = m1.point_data["radius"][lines[:, 0]] + m1.point_data["radius"][lines[:, 1]]
    assert np.all(length < 1.001 * reach) and np.all(length > 0.99 * reach)   # (centres moved since the forces)
    assert np.all(m1.point_data["displacement"] == 0)   # the zone's first snapshot is the reference
    if shutil.which("yade"):
        script = tmp_path / "open.py"
        script.write_text("import sys\nfrom yade import O\nO.load(sys.argv[1])\n"
                          "sys.stderr.write(f'BODIES {len(O.bodies)} PERIODIC {O.periodic}\\n')\n")
        out = subprocess.run(["yade", "-n", "-x", str(script), str(tmp_path / "a" / first["scene"])],
                             capture_output=True, text=True, timeout=300)
        assert f"BODIES {len(rev.sphere_ids)} PERIODIC True" in out.stderr, out.stderr[-2000:]


@pytest.mark.skipif(shutil.which("yade") is None, reason="no yade executable")
def test_yade_launched_pool_matches_the_python_launched_one_bit_for_bit(tmp_path):
    """Workers started as `yade -n -x rev_yade/workers/yade_worker.py local` (YADE's banner on their
    stdout before the protocol) give the stresses, the measures, the microstructure and the
    snapshots of Python-launched ones, bit for bit."""
    testing.packing("periodic", testing.ISO)
    results = {}
    for launcher in ("python", "yade"):
        with Pool(testing.test_config(), backend="local", n_workers=2, launcher=launcher) as pool:
            pool.initialize(np.stack([testing.ISO] * 3), void_ratio=testing.TEST_E0)
            pool.enable_microstructure()
            stress, measures = testing.run_scenario(pool, initialize=False)
            entries = pool.snapshot([1], tmp_path / launcher, 0.0)
            results[launcher] = stress, measures, pool.diagnostics(), entries
    (s1, m1, d1, e1), (s2, m2, d2, e2) = results["python"], results["yade"]
    assert np.array_equal(s1, s2)
    assert m1.keys() == m2.keys() and all(np.array_equal(m1[k], m2[k]) for k in m1)
    assert d1.keys() == d2.keys() and "fabric" in d1 and all(np.array_equal(d1[k], d2[k], equal_nan=True) for k in d1)
    assert d1["fabric"].shape == (3, 3, 3) and np.all(d1["work_input"] != 0)
    assert e1 == e2 and len(e1) == 1
    _, a1 = _vtu_arrays(tmp_path / "python" / e1[0]["vtu"])
    _, a2 = _vtu_arrays(tmp_path / "yade" / e2[0]["vtu"])
    assert all(np.array_equal(a1[k], a2[k]) for k in a1)


def test_a_yade_launcher_that_is_not_there_is_named():
    with pytest.raises(ValueError, match="no-such-yade"):
        Pool(testing.test_config(), backend="local", n_workers=1, launcher="/nonexistent/no-such-yade")
    with pytest.raises(ValueError, match="applies to backend 'local'"):
        Pool(testing.test_config(), backend="inline", n_workers=1, launcher="yade")


def test_yade_worker_script_runs_under_python_only_as_main():
    """Importing the worker script (e.g. a tool scanning modules) serves nothing."""
    out = subprocess.run([sys.executable, "-c", "import rev_yade.workers.yade_worker"], cwd=ROOT, timeout=120,
                         capture_output=True, text=True, stdin=subprocess.DEVNULL)
    assert out.returncode == 0, out.stderr


def test_a_column_run_records_the_microstructure_and_snapshots_without_changing_its_results(tmp_path):
    """The 3-zone DEM column of run_helpers, plain and with [output] microstructure and snapshots
    [0.0, 0.02, "end"] of zones 0 and 2: every dataset of the plain run equal bit for bit in the
    other; the microstructure in every row ([n, 3], fabrics [n, 3, 3]; its energy terms from 0 at
    the first row); index.json, a PVD per zone over its VTUs, figures/force_networks.png."""
    import json

    import meshio
    from run_helpers import dem3_config

    from fvm.app.run import run
    from fvm.io import results
    plain = results.read(run(dem3_config(tmp_path, "plain"), tmp_path / "plain") / "results.h5")
    extra_cfg = dem3_config(tmp_path, "extra", run='\n[output]\nmicrostructure = true\n'
                                                   'snapshots = [0.0, 0.02, "end"]\nsnapshot_zones = [0, 2]\n')
    out = run(extra_cfg, tmp_path / "extra")
    extra = results.read(out / "results.h5")
    for key in plain:
        if key != "attrs":
            assert np.array_equal(plain[key], extra[key], equal_nan=True), key
    # each zone's packing is named in results.h5 (a seed does not pin one): its key is a packing in
    # the cache whose own record has the e reported
    cache = Path(os.environ["GEOMS_CACHE"])
    origin = json.loads(plain["attrs"]["provenance"])
    assert [r["zone"] for r in origin] == [0, 1, 2]
    for r in origin:
        meta = json.loads((cache / f"{r['key']}.json").read_text())["meta"]
        assert r["e"] == meta["e"] and r["coordination"] > 0 and r["mechanical_coordination"] > 0
    n = len(extra["time"])
    assert extra["zones/fabric"].shape == (n, 3, 3, 3) and extra["zones/sliding_fraction"].shape == (n, 3)
    assert np.all(extra["zones/work_input"][0] == 0) and np.all(extra["zones/dissipation_friction"][-1] > 0)
    np.testing.assert_allclose(np.trace(extra["zones/fabric"], axis1=2, axis2=3), 1.0, rtol=1e-12)
    index = json.loads((out / "snapshots" / "index.json").read_text())
    assert len(index) == 6 and {(e["zone"], e["requested"]) for e in index} == {
        (z, r) for z in (0, 2) for r in (0.0, 0.02, "end")}
    for z in (0, 2):
        pvd = (out / "snapshots" / f"zone_{z:04d}.pvd").read_text()
        assert pvd.count("<DataSet") == 3
        mine = [e for e in index if e["zone"] == z]
        for e in mine:
            mesh = meshio.read(out / "snapshots" / e["vtu"])
            assert len(mesh.cells_dict["vertex"]) == e["particles"] and len(mesh.cells_dict["line"]) == e["contacts"]
            assert (out / "snapshots" / e["scene"]).is_file()
    assert (out / "figures" / "force_networks.png").is_file()
