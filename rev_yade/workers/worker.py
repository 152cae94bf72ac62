"""Worker side: a set of REVs (one YADE scene each) answering the host's requests.

`serve(recv, send)` is the one serve loop, whatever carries the messages (`transports`): the
first message configures the worker (`Configure`), every later one gets a `Reply`, `Close` ends
it. `Session` answers one message at a time (the inline transport calls it directly); `Worker`
holds the REVs and does the work.
"""
from __future__ import annotations

import sys
import time
import traceback

import numpy as np

from ..config import RevConfig
from .messages import (DIAG_KEYS, MICRO_KEYS, Close, Configure, Initialize, Microstructure, Probe, Reply, RestoreState,
                       SaveState, Snapshot, Step)


def _progress(line: str) -> None:
    """Packing progress on stderr (a local worker's stderr is the host's)."""
    print(f"[packings] {line}", file=sys.stderr, flush=True)


def _stack(results: list[dict], keys=DIAG_KEYS) -> dict:
    return {k: np.array([r[k] for r in results]) for k in keys if k in results[0]}


class Worker:
    """The REVs of one worker, by zone."""

    def __init__(self, cfg: RevConfig):
        from ..dem import yadeenv
        yadeenv.load()
        self.cfg = cfg
        self.revs: dict = {}
        self._handlers = {Initialize: self.initialize, Step: self.step, Probe: self.probe,
                          SaveState: self.save_state, RestoreState: self.restore_state, Close: lambda m: True,
                          Microstructure: self.microstructure, Snapshot: self.snapshot}

    def handle(self, message):
        return self._handlers[type(message)](message)

    def initialize(self, message: Initialize):
        from ..dem.packing import describe, load_or_prepare
        metas, res, kk, gg = [], [], [], []
        t0 = time.monotonic()
        n = len(message.zones)
        for done, start in enumerate(message.zones, start=1):
            zone, stress, e0, seed = start.zone, start.stress, start.void_ratio, start.seed
            t = time.monotonic()
            try:
                rev, loaded = load_or_prepare(self.cfg, stress, e0, seed,
                                              log=lambda line, z=zone: _progress(f"zone {z}: {line.strip()}"))
            except (RuntimeError, ValueError) as exc:
                raise RuntimeError(f"zone {zone} (goal stress {np.round(np.diag(stress))} Pa, e0 {e0:.4f}): "
                                   f"{exc}") from None
            elapsed = time.monotonic() - t0
            how = "loaded from the cache" if loaded else f"prepared in {time.monotonic() - t:.0f} s"
            _progress(f"zone {zone} {how}: {describe(rev.meta['identity'])}; {done}/{n} of this worker's zones, "
                      f"elapsed {elapsed:.0f} s, ETA {elapsed / done * (n - done):.0f} s")
            self.revs[zone] = rev
            k, g = rev.moduli()
            kk.append(k)
            gg.append(g)
            m = rev.meta
            metas.append(dict(zone=zone, loaded=loaded, e=m["e"], mu_c=m["mu_c"], dt_crit=m["dt_crit"],
                              stress=np.array(m["stress"]), prep_seconds=m["prep_seconds"], identity=m["identity"]))
            res.append(rev.measure())
        return dict(meta=metas, K=np.array(kk), G=np.array(gg), **_stack(res))

    def step(self, message: Step):
        out, seconds = [], []
        dt = message.dt
        for z, g in zip(message.zones, message.velocity_gradient):
            t = time.perf_counter()
            out.append(self.revs[z].step(g, dt))
            seconds.append(time.perf_counter() - t)
        return dict(_stack(out), seconds=np.array(seconds))

    def probe(self, m: Probe):
        return np.array([self.revs[z].probe(m.direction, m.strain, m.relax, m.one_sided) for z in m.zones])

    def microstructure(self, message: Microstructure):
        if message.start:
            for z in message.zones:
                self.revs[z].track_energy()
        return _stack([self.revs[z].microstructure() for z in message.zones], MICRO_KEYS)

    def snapshot(self, message: Snapshot):
        from ..snapshot import write
        return [write(self.revs[z], message.directory, z, message.time) for z in message.zones]

    def save_state(self, message: SaveState):
        return [self.revs[z].to_bytes() for z in message.zones]

    def restore_state(self, message: RestoreState):
        kk, gg, tracked = [], [], []
        for z, b in zip(message.zones, message.blobs):
            if z not in self.revs:
                from ..dem.scene import Rev
                self.revs[z] = Rev.from_bytes(self.cfg, b)
            else:
                self.revs[z].load_bytes(b)
            k, g = self.revs[z].moduli()
            kk.append(k)
            gg.append(g)
            tracked.append(self.revs[z].energy_tracked)
        return dict(K=np.array(kk), G=np.array(gg), tracked=np.array(tracked))


class Session:
    """One worker's side of the conversation: ``Configure`` first (no reply), then one ``Reply``
    per request from a :class:`Worker` made at the first of them (so that a failure to load
    YADE or a bad config is reported to the host, which raises)."""

    def __init__(self):
        self.config, self.worker, self.error = None, None, "no Configure message before the first request"

    def handle(self, message) -> Reply | None:
        if isinstance(message, Configure):
            try:
                self.config, self.error = RevConfig(**message.config), ""
            except Exception:
                self.error = traceback.format_exc()
            return None
        if isinstance(message, Close) and self.worker is None:   # an idle worker never loads YADE
            return Reply(True, True)
        try:
            if self.worker is None:
                if self.config is None:
                    raise RuntimeError(self.error)
                self.worker = Worker(self.config)
            return Reply(True, self.worker.handle(message))
        except Exception:  # reported to the host, which raises
            return Reply(False, error=traceback.format_exc())


def serve(recv, send) -> None:
    """Answer messages until ``Close`` or the end of the input: ``recv()`` returns the next
    message (EOFError at the end), ``send(reply)`` sends a reply."""
    session = Session()
    while True:
        try:
            message = recv()
        except EOFError:
            return
        reply = session.handle(message)
        if reply is not None:
            send(reply)
        if isinstance(message, Close):
            return
