"""A group of workers behind their transports: send one request to each, gather the replies.

A worker that dies (end of file, broken pipe) or does not answer by the deadline is a
:class:`WorkerError` naming the worker and its zones; every worker is then killed (``lost``), and
where the backend can start new workers (``RESTARTABLE``: local) the error is a
:class:`WorkerLost`, which the pool repairs at its next ``restore``. A worker that answers with
an error (its traceback) raises a plain WorkerError, the others left running.
"""
from __future__ import annotations

import time

from fvm.material import MaterialLost

from .messages import Configure
from .transports import backend as backend_module
from .transports import start


class WorkerError(RuntimeError):
    """A worker died, hung or failed; the message names the worker and its zones."""


class WorkerLost(WorkerError, MaterialLost):
    """A worker died or hung and the backend can start new ones (Material rule 10)."""


class WorkerGroup:
    def __init__(self, backend: str, config, n_workers: int | None, launcher: str | None = None):
        self.restartable = getattr(backend_module(backend), "RESTARTABLE", False)
        self.transports = start(backend, config, n_workers, launcher)
        self.closed = self.lost = False
        for t in self.transports:   # the config is the first message
            self._send(t, Configure(config.to_dict()), [])

    def __len__(self) -> int:
        return len(self.transports)

    def call(self, messages: list, zones: list, timeout: float | None) -> list:
        """Send ``messages[w]`` to worker w (None: nothing), gather the replies' values in worker
        order (None where nothing was sent). ``zones[w]`` names worker w's zones in errors;
        ``timeout`` (s) bounds the wait for all replies (None: no bound)."""
        active = [t for t in self.transports if messages[t.wid] is not None]
        for t in active:
            self._send(t, messages[t.wid], zones)
        deadline = None if timeout is None else time.monotonic() + timeout
        out = [None] * len(self.transports)
        failed = None
        for t in active:          # read every reply before raising: pipes stay in step
            name = type(messages[t.wid]).__name__
            try:
                reply = t.recv(deadline)
            except EOFError:
                self._fail(t, zones, f"died ({t.status()})")
            except TimeoutError:
                self._fail(t, zones, f"hung: no answer to {name} within {timeout} s ({t.status()})")
            if not reply.ok and failed is None:
                failed = (t, f"failed on {name}:\n{reply.error}")
            out[t.wid] = reply.value
        if failed:
            self._fail(*failed[:1], zones, failed[1], kill=False)
        return out

    def _send(self, t, message, zones):
        try:
            t.send(message)
        except (BrokenPipeError, OSError):
            self._fail(t, zones, "died (broken pipe)")

    def _fail(self, t, zones, what, kill=True):
        if kill:
            self.kill()
            self.lost = True
        listed = zones[t.wid].tolist() if len(zones) > t.wid else []
        error = WorkerLost if kill and self.restartable else WorkerError
        raise error(f"rev_yade worker {t.wid} (zones {listed}) {what}")

    def kill(self) -> None:
        for t in self.transports:
            t.kill()
        self.closed = True

    def join(self, timeout: float) -> None:
        for t in self.transports:
            t.join(timeout)

    def pids(self) -> list[int]:
        return [t.pid for t in self.transports if t.pid is not None]
