"""A packing's fingerprint, and the reference one that pins the preparation to ``CACHE_VERSION``.

The packing cache trusts that a key names one packing: the same config, goal, e0 and seed give the
same spheres on any machine and with any code of the same ``CACHE_VERSION``. Measured (issue 22):
seeds 1 and 3 gave the same packings (mu_c and e to 16 digits) on an AMD EPYC (AVX2) and an Intel
AVX-512 Xeon, and with OpenBLAS's Haswell and Nehalem kernels. A change to the preparation that
moves a packing without a version bump leaves stale packings under live keys (the size study's
seed-3 packing, e 0.7638, came from such a cache: today's code makes e 0.7598). The reference in
``data/reference/packing_fingerprint.json`` is a small packing prepared with the current code;
``tests/test_packing_fingerprint.py`` prepares it afresh and compares.

    OMP_NUM_THREADS=1 .venv/bin/python -m studies.packing_fingerprint [--write]
"""
from __future__ import annotations

import hashlib
import tempfile

import numpy as np

from .config import CACHE_VERSION, RevConfig

REFERENCE = "reference/packing_fingerprint.json"   # under the data root (fvm.spec.data)
CASE = dict(config=dict(n_particles=100, model=1, scale=10.0, seed=7), e0=0.70,
            goal=[[-100e3, 0, 0], [0, -100e3, 0], [0, 0, -100e3]])


def fingerprint(rev) -> dict:
    """The search's trials (mu_c, e), the final e and stress (Pa, diagonal), and a sha256 of every
    sphere's unwrapped centre and radius (float64 bytes) straight from YADE."""
    from .dem import yadeenv
    rev.activate()
    O = yadeenv.load().O
    spheres = np.array([[*O.bodies[i].state.pos, O.bodies[i].shape.radius] for i in rev.sphere_ids.tolist()])
    return dict(trials=rev.meta["trials"], e=rev.meta["e"], stress=np.diag(np.asarray(rev.meta["stress"])).tolist(),
                spheres_sha256=hashlib.sha256(spheres.tobytes()).hexdigest())


def prepare_case() -> dict:
    """Prepare the reference case in an empty cache -> {cache_version, case, fingerprint}."""
    from .dem.packing import load_or_prepare
    with tempfile.TemporaryDirectory() as cache:
        cfg = RevConfig(**CASE["config"], cache_dir=cache)
        rev, loaded = load_or_prepare(cfg, np.array(CASE["goal"]), CASE["e0"], cfg.seed)
        assert not loaded
        return dict(cache_version=CACHE_VERSION[cfg.boundary], case=CASE, fingerprint=fingerprint(rev))
