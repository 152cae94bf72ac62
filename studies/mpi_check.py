"""Run the test scenario on the MPI backend; rank 0 writes the stresses to an .npz file.

    mpiexec -n 1 python -m studies.mpi_check out.npz : -n 2 python -m rev_yade.workers mpi
    mpiexec -n 3 python -m studies.mpi_check out.npz       # the same, ranks > 0 serve here

(as root, add --allow-run-as-root --oversubscribe).
"""
from __future__ import annotations

import sys

import numpy as np

from rev_yade import Pool, testing
from rev_yade.workers.transports import mpi


def main() -> None:
    if mpi.rank() > 0:      # SPMD launch: this rank is a worker
        mpi.serve_main()
        return
    pool = Pool(testing.test_config(), backend="mpi")
    stresses, diag = testing.run_scenario(pool)
    pool.close()
    np.savez(sys.argv[1], stresses=stresses, n_workers=pool.n_workers,
             **{f"diag_{k}": v for k, v in diag.items()})


if __name__ == "__main__":
    main()
