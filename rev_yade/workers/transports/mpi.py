"""Backend 'mpi': rank 0 is the host, ranks 1..N-1 the workers (mpi4py; one worker per rank).

Ranks above 0 serve through :func:`serve_main`, called by

    mpiexec -n N python -m fvm run CONFIG --out DIR     (every rank; the engine's ``serve_worker``)
    mpiexec -n 1 python -m fvm run CONFIG --out DIR : -n N python -m rev_yade.workers mpi   (MPMD)

or by a script on its ranks above 0 (``studies/mpi_check.py``). Both sides poll (no
busy-wait), so the host can time out, on large messages too (pickles sent as bytes, Isend and
Irecv polled); a waiting worker backs off to at most ``IDLE_POLL``. A rank cannot be restarted:
after a failure (``kill``) rank 0 aborts the job as it exits (MPI_Abort), since its workers
would otherwise wait for it forever.
"""
from __future__ import annotations

import pickle
import time

from ..worker import serve
from . import NoProcess, ignore_host_signals

REQUEST, REPLY = 1, 2   # message tags
POLL = 2e-4             # s between probes
IDLE_POLL = 0.02        # s between a waiting worker's probes at most (it sleeps 1 % of its wait so far)
FAILED_EXIT = 3         # MPI_Abort's error code after a failure


def _comm():
    from mpi4py import MPI
    return MPI.COMM_WORLD


def rank() -> int:
    return _comm().Get_rank()


class MpiTransport(NoProcess):
    """Host-side handle of MPI rank ``wid + 1``."""

    def __init__(self, wid: int, comm):
        self.wid, self.comm, self.rank = wid, comm, wid + 1
        self._sending = None

    def send(self, message) -> None:
        self._sending = _isend(self.comm, message, self.rank, REQUEST)   # completed in recv

    def recv(self, deadline):
        if self._sending is not None:   # a large request waits for the worker: bounded like its reply
            _poll(self._sending[0].Test, deadline)
            self._sending = None
        return _receive(self.comm, self.rank, REPLY, deadline)

    def status(self) -> str:
        return "unknown (MPI)"

    def kill(self) -> None:
        """A rank cannot be stopped alone: abort the whole job when this process exits."""
        _abort_at_exit(self.comm)


_aborting = []


def _abort_at_exit(comm) -> None:
    if not _aborting:
        import atexit
        _aborting.append(comm)
        atexit.register(comm.Abort, FAILED_EXIT)   # runs before mpi4py's MPI_Finalize (registered earlier)


def _poll(done, deadline: float | None = None, backoff: bool = False) -> None:
    """Wait until ``done()``; TimeoutError past ``deadline``; sleeps POLL, or with ``backoff`` 1 % of
    the wait so far (at most IDLE_POLL)."""
    t0 = time.monotonic()
    while not done():
        now = time.monotonic()
        if deadline is not None and now > deadline:
            raise TimeoutError
        time.sleep(min(IDLE_POLL, max(POLL, 0.01 * (now - t0))) if backoff else POLL)


def _isend(comm, obj, dest: int, tag: int):
    """Start sending ``obj`` (pickled); (request, buffer): the buffer must live until it completes."""
    from mpi4py import MPI
    data = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
    return comm.Isend([data, MPI.BYTE], dest=dest, tag=tag), data


def _receive(comm, source: int, tag: int, deadline: float | None = None, backoff: bool = False):
    """The next object from ``source``; every wait bounded by ``deadline`` (a sender stopped in
    the middle of a large message cannot block the host)."""
    from mpi4py import MPI
    status = MPI.Status()
    _poll(lambda: comm.Iprobe(source=source, tag=tag, status=status), deadline, backoff)
    buf = bytearray(status.Get_count(MPI.BYTE))
    _poll(comm.Irecv([buf, MPI.BYTE], source=source, tag=tag).Test, deadline)
    return pickle.loads(buf)


def start(config, n_workers):
    """One transport per rank above 0 (``n_workers`` is the MPI size - 1; a value given is ignored)."""
    comm = _comm()
    if comm.Get_size() < 2:
        raise ValueError("Pool: backend 'mpi' needs at least 2 ranks (mpiexec -n N, N >= 2)")
    if comm.Get_rank() != 0:
        raise ValueError(f"Pool: backend 'mpi' on rank {comm.Get_rank()}: only rank 0 hosts the pool; ranks above 0 "
                         f"serve: `python -m rev_yade.workers mpi`, or call rev_yade.workers.transports.mpi.serve_main()")
    return [MpiTransport(i, comm) for i in range(comm.Get_size() - 1)]


def serve_main() -> None:
    """Worker side on a rank above 0: answer rank 0 until it sends Close."""
    ignore_host_signals()
    comm = _comm()
    serve(lambda: _receive(comm, 0, REQUEST, backoff=True), lambda reply: _poll(_isend(comm, reply, 0, REPLY)[0].Test))
