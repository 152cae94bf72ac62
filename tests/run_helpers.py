"""Whole runs through the CLI in their own processes: start, signal, count rows, compare files."""
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

import h5py
import numpy as np

from conftest import DATA, REPO
from fvm.app import checkpoint
from fvm.io import results
from fvm.material import conformance

MPIEXEC = ["mpiexec", "--allow-run-as-root", "--oversubscribe"]   # OpenMPI as root, more ranks than cores

# a 3-zone column whose REVs are the top three of the default DEM column (same zone stresses with
# the water table at the surface: the same cached packings); about 38 macro steps of 1.06e-3 s
DEM3 = f"""
[run]
engine = "rev_yade"
duration = 0.04
output_interval = 0.002
checkpoint_every = 0.01
{{run}}
[mesh]
zones = 3
[material]
relative_density = 0.6
n_particles = 300
model = 1
scale = 100.0
damping = 0.6
{{material}}
[water]
table = 3.0
biot_modulus = 2e8
[motion]
file = "{DATA / 'ground_motions' / 'RSN765_LOMAP_G01090.AT2'}"
pga = 0.8
strongest = 6.0
[damping]
kind = "rayleigh"
ratio = 0.02
frequency = 5.0
[soil]
density = 1950.0
k0 = 0.5
[equilibrium]
ratio = 1e-2
max_steps = 400
"""


def dem3_config(tmp_path, name, material='workers = 2', run=""):
    cfg = tmp_path / f"{name}.toml"
    cfg.write_text(DEM3.format(material=material, run=run))
    return cfg


def start(cfg, out, launcher=(), command="run"):
    """The CLI in its own process group (a DEM run's workers are its children); ``launcher``:
    e.g. ``MPIEXEC + ["-n", "4"]``; ``command`` 'resume' continues ``out`` (cfg unused)."""
    env = {**os.environ, "HDF5_USE_FILE_LOCKING": "FALSE", "OMP_NUM_THREADS": "1"}
    args = ["run", str(cfg), "--out", str(out)] if command == "run" else ["resume", str(out)]
    return subprocess.Popen([*launcher, sys.executable, "-m", "fvm", *args], cwd=REPO, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, start_new_session=True)


def wait_for(proc, condition, timeout=900):   # DEM, cold cache: preparation first
    t0 = time.monotonic()
    while not condition():
        assert proc.poll() is None, f"run ended early: {proc.stderr.read()}"
        assert time.monotonic() - t0 < timeout
        time.sleep(0.02)


def wait_for_checkpoints(proc, out, count: int, timeout=900):
    """Return once the run has written ``count`` checkpoints after the one that starts its shaking
    (each is a new file moved into place): a point of the run's progress, not of the wall clock,
    so that a signal sent next lands during shaking however fast or loaded the machine is.
    A new checkpoint is a change of (inode, mtime, size): the filesystem may give the new file the
    inode its predecessor freed (ext4 alternates two), so an inode alone does not tell."""
    path = Path(out) / checkpoint.NAME

    def signature():
        st = os.stat(path)
        return st.st_ino, st.st_mtime_ns, st.st_size

    wait_for(proc, path.exists, timeout)
    last = signature()
    for _ in range(count):
        wait_for(proc, lambda: signature() != last, timeout)
        last = signature()


def signal_when(proc, condition, sig=signal.SIGKILL, timeout=900):
    """Send ``sig`` to the whole run once ``condition()`` holds; its exit code."""
    wait_for(proc, condition, timeout)
    os.killpg(proc.pid, sig)
    return proc.wait()


def children(pid) -> list[int]:
    """The process ids of ``pid``'s children (Linux /proc), sorted."""
    return sorted(conformance.children(pid))


def rows(path):
    try:
        return results.n_rows(path)
    except (OSError, KeyError):
        return 0


def datasets(path) -> dict:
    """Every dataset of an HDF5 file by name."""
    out = {}
    with h5py.File(path, "r") as f:
        f.visititems(lambda name, obj: out.__setitem__(name, obj[()]) if isinstance(obj, h5py.Dataset) else None)
    return out


def assert_same_datasets(a_path, b_path):
    """The two files hold the same datasets, equal bit for bit."""
    a, b = datasets(a_path), datasets(b_path)
    assert sorted(a) == sorted(b)
    for key in a:
        assert a[key].dtype == b[key].dtype and a[key].shape == b[key].shape, key
        assert np.array_equal(a[key], b[key]), key


def mpi_ranks(pid) -> dict[int, int]:
    """{MPI rank: process id} of the ranks an ``mpiexec`` (process ``pid``) started on this host."""
    ranks = {}
    for child in children(pid):
        try:
            with open(f"/proc/{child}/environ") as f:
                env = dict(v.split("=", 1) for v in f.read().split("\0") if "=" in v)
        except OSError:   # ended meanwhile
            continue
        if "OMPI_COMM_WORLD_RANK" in env:
            ranks[int(env["OMPI_COMM_WORLD_RANK"])] = child
    return ranks
