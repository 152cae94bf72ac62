"""The CLI under mpiexec: ``mpiexec -n N python -m fvm run`` (rank 0 hosts, the others serve the
REVs) writes the local pool's results.h5 bit for bit, at fewer, as many and more worker ranks than
zones; a killed rank aborts the job, leaves its last checkpoint, and ``resume`` under a new
mpiexec continues from it to the same results."""
import os
import random
import signal

import numpy as np
import pytest

from fvm.app import checkpoint, run
from run_helpers import (MPIEXEC, assert_same_datasets, datasets, dem3_config, mpi_ranks, start,
                         wait_for_checkpoints)

pytestmark = [pytest.mark.yade, pytest.mark.mpi]
MPI = 'backend = "mpi"'


@pytest.fixture(scope="module")
def local(tmp_path_factory):
    d = tmp_path_factory.mktemp("local")
    return run.run(dem3_config(d, "c"), d / "out") / "results.h5"   # two local workers


@pytest.mark.parametrize("ranks", [3, 4, 11])   # 2 workers for 3 zones, one each, 7 idle
def test_mpiexec_run_equals_the_local_pool(tmp_path, local, ranks):
    out = tmp_path / "out"
    proc = start(dem3_config(tmp_path, "c", material=MPI), out, MPIEXEC + ["-n", str(ranks)])
    _, err = proc.communicate(timeout=600)
    assert proc.returncode == 0, err
    assert err.count("loaded from the cache") == 3   # each zone's REV on one rank
    busy = err.split("workers busy ")[1].split(")")[0].split("/")
    assert len(busy) == ranks - 1, err
    assert_same_datasets(local, out / "results.h5")


def test_a_killed_rank_leaves_the_checkpoint_and_resume_under_mpiexec_continues(tmp_path, local):
    out = tmp_path / "out"
    launcher = MPIEXEC + ["-n", "4"]
    proc = start(dem3_config(tmp_path, "c", material=MPI), out, launcher)
    wait_for_checkpoints(proc, out, random.choice([0, 1, 2]))     # a random point of the shaking
    rank = random.choice([1, 2, 3])
    os.kill(mpi_ranks(proc.pid)[rank], signal.SIGKILL)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode != 0, f"rank {rank} killed after the end? {err}"
    assert checkpoint.header(out / checkpoint.NAME)["exact"] is True    # a scheduled checkpoint, not a safety save
    resumed = start(None, out, launcher, command="resume")
    _, err = resumed.communicate(timeout=600)
    assert resumed.returncode == 0, err
    assert_same_datasets(local, out / "results.h5")


def test_a_hung_rank_ends_the_job_after_the_timeout(tmp_path):
    """Rank 0 names the hung worker and aborts the job as it exits (its workers would otherwise
    wait for it forever: without MPI_Abort this job did not end within 40 s)."""
    out = tmp_path / "out"
    proc = start(dem3_config(tmp_path, "c", material=MPI + "\ntimeout = 3.0"), out, MPIEXEC + ["-n", "4"])
    wait_for_checkpoints(proc, out, random.choice([0, 1, 2]))
    os.kill(mpi_ranks(proc.pid)[2], signal.SIGSTOP)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 3, err
    assert "hung: no answer" in err and "fvm resume" in err, err


def test_sigusr1_to_mpiexec_writes_a_safety_checkpoint_and_resume_completes_the_run(tmp_path, local):
    """What a batch script's trap does before a wall-time limit (docs/cluster.md): mpiexec passes
    SIGUSR1 to every rank, the workers ignore it, rank 0 writes a safety checkpoint and stops.
    The resumed run has the local run's rows up to the stop bit for bit, and all its rows (after
    the stop only within the reload round-off, which the DEM amplifies: not compared)."""
    out = tmp_path / "out"
    launcher = MPIEXEC + ["-n", "4"]
    proc = start(dem3_config(tmp_path, "c", material=MPI), out, launcher)
    wait_for_checkpoints(proc, out, random.choice([0, 1, 2]))
    os.kill(proc.pid, signal.SIGUSR1)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 4 and ("safety checkpoint" in err or "before shaking" in err), err
    stopped = checkpoint.header(out / checkpoint.NAME)
    # stopped during shaking: a safety save (no reload); at the start checkpoint: that one, exact
    assert stopped["exact"] is ("before shaking" in err)
    resumed = start(None, out, launcher, command="resume")
    _, err = resumed.communicate(timeout=600)
    assert resumed.returncode == 0, err
    a, b = datasets(local), datasets(out / "results.h5")
    assert np.array_equal(a["time"], b["time"])
    n = stopped["rows"]
    for key in a:
        if key.startswith(("nodes/", "zones/")) and key != "nodes/ids":
            assert np.array_equal(a[key][:n], b[key][:n]), key
