"""REV pool: determinism across backends, checkpoints, cache, dead/hung workers, input errors."""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from rev_yade import Pool, WorkerError, WorkerLost, testing
from rev_yade.workers.messages import RestoreState
from rev_yade.config import RevConfig

pytestmark = pytest.mark.yade
ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def inline_run():
    testing.packing("periodic", testing.ISO)  # make sure the cache holds the packing
    with Pool(testing.test_config(), backend="inline", n_workers=1) as pool:
        return testing.run_scenario(pool)


def test_two_local_workers_bit_identical_to_one_process(inline_run):
    """Also: the local workers run on jemalloc (yadeenv.malloc_preload), the inline pool on this
    process's glibc malloc, and the allocator changes no bit."""
    from fvm.material import Material
    with Pool(testing.test_config(), backend="local", n_workers=2) as pool:
        assert isinstance(pool, Material)
        for pid in pool.worker_pids():
            assert "libjemalloc" in Path(f"/proc/{pid}/maps").read_text()
        assert "libjemalloc" not in Path("/proc/self/maps").read_text(), "run pytest without LD_PRELOAD: the test " \
            "compares workers on jemalloc with an inline pool on glibc's malloc"
        stresses, diag = testing.run_scenario(pool)
        assert [z.tolist() for z in pool.zones] == [[0], [1, 2]]   # equal stresses: dealt 0, 1, 1
        t = pool.timing()   # a worker cannot have been busy longer than the host waited for it
        assert t["steps"] == 5 and np.all(t["worker_busy"] > 0) and np.all(t["worker_busy"] <= t["step_wall"])
    assert np.array_equal(stresses, inline_run[0])
    for k in ("stress_contact", "stress_inertial", "porosity", "coordination", "kinetic_energy"):
        assert np.array_equal(diag[k], inline_run[1][k]), k
    assert np.abs(stresses[-1] - stresses[0]).max() > 1.0  # the scenario does load the REVs


@pytest.mark.mpi
def test_mpi_backend_equals_local_pool(inline_run, tmp_path):
    out = tmp_path / "mpi.npz"
    cmd = ["mpiexec", "--allow-run-as-root", "--oversubscribe", "-n", "1", sys.executable, "-m", "studies.mpi_check",
           str(out), ":", "-n", "2", sys.executable, "-m", "rev_yade.workers", "mpi"]   # ranks > 0: the workers' entry
    env = dict(os.environ, OMP_NUM_THREADS="1")
    subprocess.run(cmd, check=True, timeout=300, env=env, cwd=ROOT, capture_output=True)
    res = np.load(out)
    assert int(res["n_workers"]) == 2
    assert np.array_equal(res["stresses"], inline_run[0])
    assert np.array_equal(res["diag_kinetic_energy"], inline_run[1]["kinetic_energy"])


def test_state_restore_then_100_steps_matches_unbroken_run():
    testing.packing("periodic", testing.ISO)
    with Pool(testing.test_config(), backend="inline", n_workers=1) as pool:
        pool.initialize(testing.ISO[None], void_ratio=testing.TEST_E0)
        dt = pool.packing_info[0]["dt_crit"]
        rate = testing.scenario_rates(1, 40.0)
        for _ in range(10):
            pool.step(rate, dt)
        saved = pool.state()
        a = np.array([pool.step(rate, dt) for _ in range(100)])
        pool.restore(saved)
        b = np.array([pool.step(rate, dt) for _ in range(100)])
    assert np.abs(a[-1] - a[0]).max() > 10.0
    assert np.abs(b - a).max() <= 1e-9 * np.abs(a).max()


def test_a_scene_with_an_engine_not_the_revs_is_refused_before_it_steps(tmp_path):
    """Issue 22 item 7: a checkpoint's REV scene is YADE's own archive, and a PyRunner engine in it
    would run its command as YADE steps. Loading refuses any engine but the REV's own (ValueError
    naming it), on the pool's restore too, before a step: the command never runs."""
    from rev_yade.dem import yadeenv
    from rev_yade.dem.scene import Rev
    y, marker = yadeenv.load(), tmp_path / "ran"
    testing.packing("periodic", testing.ISO)
    cfg = testing.test_config()
    with Pool(cfg, backend="inline", n_workers=1) as pool:
        pool.initialize(testing.ISO[None], void_ratio=testing.TEST_E0)
        state = pool.state()
        crafted = Rev.from_bytes(cfg, state["rev_bytes"].tobytes())
        y.O.engines = y.O.engines + [y.w.PyRunner(command=f"open({str(marker)!r}, 'w').close()", iterPeriod=1)]
        evil = crafted.to_bytes()
        y.O.step()
        assert marker.exists()                    # the crafted scene runs its command when it steps
        marker.unlink()
        with pytest.raises(ValueError, match="REV scene refused: engine 'PyRunner'"):
            Rev.from_bytes(cfg, evil)
        with pytest.raises(WorkerError, match="REV scene refused: engine 'PyRunner'"):
            pool.restore({**state, "rev_bytes": np.frombuffer(evil, np.uint8),
                          "rev_offsets": np.array([0, len(evil)])})
    assert not marker.exists()


def test_second_request_is_a_cache_load(tmp_path):
    from rev_yade.dem.packing import load_or_prepare
    cfg = RevConfig(n_particles=100, model=1, scale=10.0, cache_dir=str(tmp_path))
    t0 = time.perf_counter()
    rev1, loaded1 = load_or_prepare(cfg, testing.ISO, 0.70, 3)
    t1 = time.perf_counter()
    rev2, loaded2 = load_or_prepare(cfg, testing.ISO, 0.70, 3)
    t2 = time.perf_counter()
    assert (loaded1, loaded2) == (False, True)
    assert len(list(tmp_path.glob("*.scene"))) == 1
    rev1.activate()
    x1 = rev1.positions()
    rev2.activate()
    assert np.array_equal(rev2.positions(), x1)
    assert rev2.meta["e"] == rev1.meta["e"] and abs(rev2.meta["e"] - 0.70) <= cfg.e_tol
    assert t2 - t1 < 0.2 * (t1 - t0)
    assert cfg.packing_key(testing.ISO, 0.70, 3) != cfg.packing_key(testing.ISO, 0.70, 4)


def test_packing_key_separates_recipes_only_where_they_differ():
    """An isotropic goal is one packing whatever the recipe; a K0 goal is not, and its shape is checked."""
    k0_goal = np.diag([-50e3, -50e3, -100e3])
    iso, k0 = (testing.test_config(compaction=c) for c in ("isotropic", "k0"))
    assert iso.packing_key(testing.ISO, 0.70, 3) == k0.packing_key(testing.ISO, 0.70, 3)
    assert iso.packing_key(k0_goal, 0.70, 3) != k0.packing_key(k0_goal, 0.70, 3)
    with pytest.raises(ValueError, match="3x3"):
        iso.packing_key(np.diag(testing.ISO), 0.70, 3)


def test_killed_worker_reported_with_its_zones_within_1s():
    testing.packing("periodic", testing.ISO)
    pool = Pool(testing.test_config(), backend="local", n_workers=2)
    try:
        pool.initialize(np.stack([testing.ISO] * 4), void_ratio=testing.TEST_E0)
        dt = pool.packing_info[0]["dt_crit"]
        rates = testing.scenario_rates(4)
        pool.step(rates, dt)
        os.kill(pool.worker_pids()[1], signal.SIGKILL)
        t0 = time.monotonic()
        with pytest.raises(WorkerError, match=r"worker 1 \(zones \[1, 2\]\) died"):
            pool.step(rates, dt)
        assert time.monotonic() - t0 < 1.0
    finally:
        pool.close()


def test_hung_worker_reported_after_the_configured_timeout():
    testing.packing("periodic", testing.ISO)
    pool = Pool(testing.test_config(), backend="local", n_workers=2, timeout=0.5)
    try:
        pool.initialize(np.stack([testing.ISO] * 2), void_ratio=testing.TEST_E0)
        dt = pool.packing_info[0]["dt_crit"]
        os.kill(pool.worker_pids()[0], signal.SIGSTOP)
        t0 = time.monotonic()
        with pytest.raises(WorkerError, match=r"worker 0 \(zones \[0\]\) hung"):
            pool.step(testing.scenario_rates(2), dt)
        assert time.monotonic() - t0 < 1.5
    finally:
        pool.close()


def test_dead_and_hung_workers_are_replaced_at_restore_and_continue_bit_identically():
    """Material rule 10: after a WorkerLost, restore(state) starts new workers, which repeat what
    the live ones did from the same state."""
    from fvm.material import MaterialLost
    testing.packing("periodic", testing.ISO)
    pool = Pool(testing.test_config(), backend="local", n_workers=2)
    try:
        pool.initialize(np.stack([testing.ISO] * 3), void_ratio=testing.TEST_E0)
        dt = 8.5 * pool.packing_info[0]["dt_crit"]
        rates = testing.scenario_rates(3)
        for _ in range(3):
            pool.step(rates, dt)
        saved = pool.state()
        pool.restore(saved)                      # live workers, as a scheduled checkpoint does
        unbroken = np.array([pool.step(rates, dt) for _ in range(10)])
        pids = pool.worker_pids()
        os.kill(pids[1], signal.SIGKILL)
        with pytest.raises(MaterialLost, match=r"worker 1 \(zones \[1, 2\]\) died"):
            pool.step(rates, dt)
        pool.restore(saved)
        assert not set(pool.worker_pids()) & set(pids)
        after_death = np.array([pool.step(rates, dt) for _ in range(10)])
        os.kill(pool.worker_pids()[0], signal.SIGSTOP)
        pool.timeout = 1.0
        with pytest.raises(WorkerLost, match=r"worker 0 \(zones \[0\]\) hung"):
            pool.step(rates, dt)
        pool.timeout = None
        pool.restore(saved)
        after_hang = np.array([pool.step(rates, dt) for _ in range(10)])
    finally:
        pool.close()
    assert np.abs(unbroken[-1] - unbroken[0]).max() > 1.0
    assert np.array_equal(after_death, unbroken) and np.array_equal(after_hang, unbroken)


def test_a_worker_failing_on_a_request_is_not_a_lost_worker():
    """A Python error in a worker would repeat after a rewind: a plain WorkerError."""
    pool = Pool(testing.test_config(), backend="local", n_workers=1)
    try:
        with pytest.raises(WorkerError, match="failed on RestoreState") as err:
            pool.group.call([RestoreState([0], [b"not a scene"])], [np.array([0])], 60.0)
        assert not isinstance(err.value, WorkerLost)
    finally:
        pool.close()


def test_packing_cache_keeps_the_first_writer_s_bytes(tmp_path):
    """Two ranks (or jobs) that prepared the same packing: the second continues from the first's bytes."""
    from rev_yade.dem.packing import publish
    assert publish(tmp_path, "k", b"first", "{}") == b"first"
    assert publish(tmp_path, "k", b"second", "{}") == b"first"
    assert (tmp_path / "k.scene").read_bytes() == b"first" and (tmp_path / "k.json").is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["k.json", "k.scene"]   # no temporary file left


def test_bad_inputs_raise_value_errors_naming_the_field():
    with pytest.raises(ValueError, match="boundary"):
        RevConfig(boundary="box")
    with pytest.raises(ValueError, match="damping"):
        RevConfig(damping=1.5)
    with pytest.raises(ValueError, match="backend"):
        Pool(testing.test_config(), backend="threads")
    pool = Pool(testing.test_config(), backend="inline", n_workers=1)
    with pytest.raises(ValueError, match="stress"):
        pool.initialize(np.zeros((2, 3)), void_ratio=0.65)
    with pytest.raises(ValueError, match="void_ratio"):
        pool.initialize(np.stack([testing.ISO]), void_ratio=-1.0)
    with pytest.raises(ValueError, match="compressive"):
        pool.initialize(np.stack([-testing.ISO]), void_ratio=0.65)


def test_deal_gives_every_zone_once_and_evens_a_depth_graded_cost():
    from rev_yade.pool import deal
    cost = np.linspace(60e3, 3e3, 10)       # the default column's p', bottom to top
    zones = deal(cost, 2)
    assert sorted(np.concatenate(zones).tolist()) == list(range(10))
    loads = [cost[z].sum() for z in zones]
    round_robin = [cost[0::2].sum(), cost[1::2].sum()]
    assert abs(loads[0] - loads[1]) < 0.5 * abs(round_robin[0] - round_robin[1])


def test_an_isotropic_goal_has_one_key_however_it_is_spelled():
    """np.diag([-p] * 3) has +0.0 off the diagonal, -p * np.eye(3) has -0.0: one packing, one key."""
    cfg = RevConfig(n_particles=300, model=1, scale=10.0)
    assert cfg.packing_key(np.diag([-60e3] * 3), 0.7, 1) == cfg.packing_key(-60e3 * np.eye(3), 0.7, 1)


def test_compaction_floor_sets_the_compaction_stress_and_the_key_only_where_it_acts(monkeypatch):
    """compaction at max(p_goal, compaction_floor): the default (30 kPa) compacts a 5 kPa goal at
    30 kPa at the goal's stress ratio; floor 0 at the goal itself, with 30 / 5 x the servo steps;
    a 60 kPa goal is compacted at its own stress either way, under one key."""
    from rev_yade.dem import packing
    seen = []

    def fake(cfg, goal, e0, seed, iso, budget, mu_c_max, t0, log):
        seen.append((np.diag(iso).copy(), budget, mu_c_max))
        return None

    monkeypatch.setattr(packing, "_prepare", fake)
    low, high = np.diag([-2.5e3, -2.5e3, -10e3]), np.diag([-30e3, -30e3, -120e3])
    default, floor0 = testing.test_config(), testing.test_config(compaction_floor=0.0)
    packing.prepare(default, low, 0.7, 1)
    packing.prepare(floor0, low, 0.7, 1)
    packing.prepare(floor0, high, 0.7, 1)
    assert np.allclose(seen[0][0], [-15e3, -15e3, -60e3]) and seen[0][1] == packing.prep_budget(default)
    assert np.array_equal(seen[1][0], np.diag(low))
    assert seen[1][1] == int(packing.prep_budget(floor0) * 6.0) and seen[1][2] == floor0.mu
    assert np.allclose(seen[2][0], np.diag(high)) and seen[2][1] == packing.prep_budget(floor0)
    assert default.packing_key(low, 0.7, 1) != floor0.packing_key(low, 0.7, 1)
    assert default.packing_key(high, 0.7, 1) == floor0.packing_key(high, 0.7, 1)
    with pytest.raises(ValueError, match="compaction_floor"):
        testing.test_config(compaction_floor=-1.0)


def test_malloc_preload_names_the_allocator_and_refuses_a_missing_one(tmp_path):
    from rev_yade.dem import yadeenv
    jemalloc = yadeenv.MALLOCS["jemalloc"]
    assert yadeenv.malloc_preload({}) == {"LD_PRELOAD": jemalloc}
    assert yadeenv.malloc_preload({"LD_PRELOAD": "/x.so"}) == {"LD_PRELOAD": f"{jemalloc}:/x.so"}
    assert yadeenv.malloc_preload({"REV_YADE_MALLOC": "system"}) == {}
    lib = tmp_path / "libother.so"
    lib.write_bytes(b"")
    assert yadeenv.malloc_preload({"REV_YADE_MALLOC": str(lib)}) == {"LD_PRELOAD": str(lib)}
    with pytest.raises(ValueError, match="REV_YADE_MALLOC='tcmalloc'"):
        yadeenv.malloc_preload({"REV_YADE_MALLOC": "tcmalloc"})
