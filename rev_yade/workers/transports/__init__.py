"""How requests reach the workers: one module per backend, each behind :class:`Transport`.

A backend module ``<name>.py`` here provides ``start(config, n_workers) -> list[Transport]``
(host side) and, if its workers run elsewhere, ``serve_main()`` (worker side, run by
``python -m rev_yade.workers <name>``). A new backend (another MPI layout, Dask, ZeroMQ) is one
more file; ``Pool(backend=name)`` finds it by name.
"""
from __future__ import annotations

import importlib
import os
import pkgutil
import signal
from typing import Protocol

from ...config import RevConfig


class Transport(Protocol):
    """The host's handle of one worker."""
    wid: int               # 0 .. n_workers - 1
    pid: int | None        # the worker's process id where it has its own process

    def send(self, message) -> None:
        """Send a message (raise BrokenPipeError / OSError if the worker is gone)."""

    def recv(self, deadline: float | None):
        """The next ``Reply``; EOFError if the worker died, TimeoutError if none came by
        ``deadline`` (``time.monotonic()`` seconds; None: wait)."""

    def status(self) -> str:
        """'alive', 'exited with code N', ... for error messages."""

    def kill(self) -> None:
        """Stop the worker at once (after a failure)."""

    def join(self, timeout: float) -> None:
        """After ``Close``: let the worker end within ``timeout`` s, else kill it."""


class NoProcess:
    """Defaults of a transport whose worker has no process of its own to watch or stop."""
    pid = None

    def status(self) -> str:
        return "alive"

    def kill(self) -> None:
        pass

    def join(self, timeout: float) -> None:
        pass


def worker_count(n_workers: int | None) -> int:
    """``n_workers``, default one per core (ValueError if < 1)."""
    n_workers = n_workers or os.cpu_count() or 1
    if n_workers < 1:
        raise ValueError(f"Pool: n_workers must be >= 1, got {n_workers}")
    return n_workers


def ignore_host_signals() -> None:
    """Worker side: ignore SIGUSR1, the host's request for a safety checkpoint (fvm.app.checkpoint),
    which a batch system may send to every process of the job: the host needs its workers to write it."""
    signal.signal(signal.SIGUSR1, signal.SIG_IGN)


def names() -> list[str]:
    return sorted(m.name for m in pkgutil.iter_modules(__path__))


def backend(name: str):
    """The backend module ``name`` (ValueError naming the known ones)."""
    if name not in names():
        raise ValueError(f"Pool: backend must be one of {', '.join(repr(n) for n in names())}, got {name!r}")
    return importlib.import_module(f"{__name__}.{name}")


def start(name: str, config: RevConfig, n_workers: int | None, launcher: str | None = None) -> list[Transport]:
    """Start ``n_workers`` workers of backend ``name`` (None: the backend's default); ``launcher``
    (backend 'local' only): how each worker process is started (``local.command``)."""
    if launcher not in (None, "python"):
        if name != "local":
            raise ValueError(f"Pool: launcher {launcher!r} applies to backend 'local', not {name!r} (under MPI, "
                             f"start the ranks with the yade executable: docs/microstructure.md)")
        return backend(name).start(config, n_workers, launcher)
    return backend(name).start(config, n_workers)
