"""Backend 'local': one single-thread ``python -m rev_yade.workers local`` subprocess per worker (on
jemalloc: ``yadeenv.malloc_preload``), length-prefixed pickles over its stdin/stdout (its stderr is
the host's). A worker that dies is noticed at once (end of file on its pipe); the host polls, so it
can time out."""
from __future__ import annotations

import os
import pickle
import select
import shutil
import struct
import subprocess
import sys
import time
from pathlib import Path

from ...dem import yadeenv
from ..worker import serve
from . import ignore_host_signals, worker_count

RESTARTABLE = True   # a dead or hung worker is replaced by a new subprocess (rev_yade.workers.group)
LAUNCHER_ENV = "REV_YADE_LAUNCHER"   # the default launcher when the config names none
SYNC = b"\x00rev_yade worker protocol\x00"   # the worker's first bytes on its protocol pipe: whatever a
                                               # launcher prints before it (YADE's banner) is skipped
YADE_WORKER = Path(__file__).resolve().parents[1] / "yade_worker.py"
REPO = Path(__file__).resolve().parents[3]   # holds rev_yade and fvm: PYTHONPATH of a yade-launched worker


def command(launcher: str | None = None) -> tuple[list[str], dict]:
    """(argv, extra environment) of a worker. ``launcher``: "python" (this interpreter: ``python -m
    rev_yade.workers local``), "yade" (the ``yade`` on PATH) or the path of a yade executable (``yade
    -n -x rev_yade/workers/yade_worker.py local``: no GUI, exits when done; YADE's own Python runs
    the worker); None: $REV_YADE_LAUNCHER, else "python". ValueError if the executable is not found."""
    launcher = launcher or os.environ.get(LAUNCHER_ENV) or "python"
    if launcher == "python":
        return [sys.executable, "-m", "rev_yade.workers", "local"], {}
    exe = shutil.which(launcher)
    if exe is None:
        raise ValueError(f"Pool: launcher {launcher!r}: no such executable (\"python\", \"yade\" on PATH, or the "
                         f"path of a yade executable)")
    path = os.pathsep.join(p for p in (str(REPO), os.environ.get("PYTHONPATH")) if p)
    return [exe, "-n", "-x", str(YADE_WORKER), "local"], {"PYTHONPATH": path}


class LocalTransport:
    def __init__(self, wid: int, launcher: str | None = None):
        self.wid = wid
        argv, extra = command(launcher)
        env = dict(os.environ, OMP_NUM_THREADS="1", **yadeenv.malloc_preload(), **extra)
        self.proc = subprocess.Popen(argv, stdin=subprocess.PIPE, stdout=subprocess.PIPE, env=env, bufsize=0)
        self.pid = self.proc.pid
        self.fd_out, self.fd_in = self.proc.stdin.fileno(), self.proc.stdout.fileno()
        self.synced = False

    def send(self, message) -> None:
        send_frame(self.fd_out, message)

    def recv(self, deadline):
        if not self.synced:
            skip_to_sync(self.fd_in, deadline)
            self.synced = True
        return recv_frame(self.fd_in, deadline)

    def status(self) -> str:
        rc = self.proc.poll()
        return "alive" if rc is None else f"exited with code {rc}"

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait()

    def join(self, timeout: float) -> None:
        try:
            self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.kill()


def start(config, n_workers, launcher: str | None = None):
    return [LocalTransport(i, launcher) for i in range(worker_count(n_workers))]


def skip_to_sync(fd: int, deadline: float | None = None) -> bytes:
    """Read ``fd`` up to and including SYNC; -> what came before it (a launcher's banner)."""
    seen = b""
    while not seen.endswith(SYNC):
        seen += _read_exact(fd, 1, deadline)
    return seen[:-len(SYNC)]


def send_frame(fd: int, obj) -> None:
    data = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
    buf = memoryview(struct.pack("<Q", len(data)) + data)
    while buf:
        n = os.write(fd, buf)
        buf = buf[n:]


def recv_frame(fd: int, deadline: float | None = None):
    """The next object on ``fd``; EOFError at its end, TimeoutError if incomplete by ``deadline``."""
    (n,) = struct.unpack("<Q", _read_exact(fd, 8, deadline))
    return pickle.loads(_read_exact(fd, n, deadline))


def _read_exact(fd: int, n: int, deadline: float | None) -> bytes:
    chunks = []
    while n:
        left = None if deadline is None else deadline - time.monotonic()
        if left is not None and (left <= 0 or not select.select([fd], [], [], left)[0]):
            raise TimeoutError
        b = os.read(fd, min(n, 1 << 20))
        if not b:
            raise EOFError
        chunks.append(b)
        n -= len(b)
    return b"".join(chunks)


def serve_main() -> None:
    """Worker side: the protocol on the original stdin/stdout; anything printed goes to stderr."""
    ignore_host_signals()
    os.environ["OMP_NUM_THREADS"] = "1"
    fd_out = os.dup(1)
    os.dup2(2, 1)
    fd_in = os.dup(0)
    os.write(fd_out, SYNC)
    serve(lambda: recv_frame(fd_in), lambda reply: send_frame(fd_out, reply))
