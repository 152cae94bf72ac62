"""Checkpoints on a schedule fixed in simulated time, and a wall-clock safety save on a signal.

Why a fixed schedule: a scheduled checkpoint writes the model's state and the material then
continues *from the bytes written* (``restore``), so that a killed run resumed from it repeats the
unbroken run bit for bit. For a DEM engine that reload differs from the live scene by round-off,
which the DEM amplifies; so the reloads must come at the same macro steps in every run of a
config, never at wall-clock times. The schedule: a checkpoint at the first output row at or after
each multiple of ``every`` seconds of simulated time. ``[run] checkpoint_every`` sets ``every``;
without it, it is derived once from the config and a *nominal* cost per step (not a timing, which
would differ from run to run) to come about every ``checkpoint_minutes`` of wall time. The
schedule is written into results.h5 (attribute ``checkpoint_every``) and into every checkpoint,
and ``resume`` takes it from there.

A safety save (SIGTERM or SIGUSR1, e.g. a batch system's warning before its wall-time limit)
writes the state without reloading it, so the live run is not perturbed; resuming from it repeats
the unbroken run only within the engine's reload round-off (exactly for engines whose restore is
exact, e.g. P2PSand and elasticity).

The file (``checkpoint.npz``, :data:`NAME`) is data, never code: an npz archive read with
``allow_pickle=False``, whose ``header`` member is JSON (``format``, ``rows``, ``schedule``,
``exact``, and the name, dtype and shape of every array, ``/`` joining the keys of the nested
``Model.state()``; a scalar is a 0-d array, a None has no array). A run directory may be handed on
("resume my run"): a pickle there would run any code as the user who resumes it. So :func:`load`
checks the format, the header against the arrays, and the model's part against the model's own
arrays (dtype and shape) before it restores anything, and refuses anything else with a
``ValueError`` naming the file; the material's ``restore`` checks its own part (Material rule 7;
a DEM scene's engines: ``rev_yade.dem.scene``). A ``checkpoint.pkl`` (:data:`LEGACY`, the pickled
format before issue 22) is refused, never opened.
"""
from __future__ import annotations

import dataclasses
import json
import os
import signal
import sys
import zipfile
from pathlib import Path

import numpy as np

from ..material.protocol import NominalCost

HOST_SECONDS_PER_TET = 1e-6        # nominal host cost per sub-tetrahedron and macro step (s)
MATERIAL_SECONDS_PER_ZONE = 2e-6   # nominal cost of a zone update for engines without their own
FORMAT = 3                         # 3: npz + JSON header (issue 22); 2: the pickle, refused
NAME, LEGACY = "checkpoint.npz", "checkpoint.pkl"


@dataclasses.dataclass
class Schedule:
    """A run's output and checkpoint schedule: a result row every ``record_every`` macro steps; a
    checkpoint at the first row with simulated time >= ``next_time`` (s), then ``next_time += every``
    until it is ahead of the run. Fixed at the start of a run; checkpoints carry it to ``resume``."""
    record_every: int
    every: float
    next_time: float

    def due(self, time: float) -> bool:
        return time >= self.next_time - 1e-9 * self.every

    def advance(self, time: float) -> None:
        while self.due(time):
            self.next_time += self.every


def nominal_step_seconds(model) -> float:
    """A deterministic cost of one macro step (s): the host's per-tet figure plus the material's
    ``nominal_step_seconds()`` where it has one (the ``NominalCost`` capability), else a per-zone figure."""
    material = model.material
    if isinstance(material, NominalCost):
        engine = material.nominal_step_seconds()
    else:
        engine = MATERIAL_SECONDS_PER_ZONE * model.mesh.n_zones
    return HOST_SECONDS_PER_TET * len(model.mesh.tets) + engine


def derive_every(model, checkpoint_minutes: float, output_interval: float) -> float:
    """``every`` (s of simulated time) for about ``checkpoint_minutes`` of wall time at the nominal
    cost, as a whole number (>= 1) of output intervals."""
    simulated_per_wall = model.dt / nominal_step_seconds(model)
    intervals = np.floor(60.0 * checkpoint_minutes * simulated_per_wall / output_interval)
    return float(max(1.0, intervals) * output_interval)


def save(path, model, rows: int, schedule: Schedule, reload: bool) -> None:
    """Write ``model.state()`` with the number of result rows it belongs to and the schedule
    (atomically: a kill while writing leaves the previous checkpoint). ``reload``: the material
    then continues from the written state (scheduled checkpoints); False for a safety save."""
    state = model.state()
    leaves = dict(_flatten({"model": state}))
    arrays = {key: np.asarray(value) for key, value in leaves.items() if value is not None}
    layout = {key: [a.dtype.str, list(a.shape), isinstance(leaves[key], np.ndarray)] for key, a in arrays.items()}
    header = {"format": FORMAT, "rows": int(rows), "schedule": list(dataclasses.astuple(schedule)),
              "exact": bool(reload), "arrays": layout, "none": [k for k, v in leaves.items() if v is None]}
    tmp = Path(str(path) + ".tmp")
    with open(tmp, "wb") as f:
        np.savez(f, header=np.frombuffer(json.dumps(header).encode(), np.uint8), **arrays)
    os.replace(tmp, path)
    if reload:
        model.material.restore(state["material"])


def find(out) -> Path:
    """The checkpoint of run directory ``out``, its header checked (:func:`header`; every MPI rank
    checks it alike); ``FileNotFoundError`` without one, ``ValueError`` for a ``checkpoint.pkl``
    of an older version, which is never opened."""
    path, legacy = Path(out) / NAME, Path(out) / LEGACY
    if path.is_file():
        header(path)
        return path
    if legacy.is_file():
        raise ValueError(f"resume: {legacy} is a checkpoint of an older version, a Python pickle: an unsafe "
                         f"format (loading it could run any code in it), not loaded; run the config again "
                         f"(`python -m fvm run {Path(out) / 'config.toml'} --out DIR`)")
    raise FileNotFoundError(f"resume: no checkpoint ({NAME}) in {out}")


def header(path) -> dict:
    """A checkpoint's header (``format``, ``rows``, ``schedule``, ``exact``, ``arrays``, ``none``),
    checked for this version; ``ValueError`` naming the file otherwise. Reads nothing but it."""
    def refuse(why):
        return ValueError(f"resume: {path} is not a checkpoint of this version (format {FORMAT}: an npz "
                          f"archive with a JSON header): {why}; not loaded")
    with open(path, "rb") as f:
        if f.read(4) != b"PK\x03\x04":
            raise refuse("not an npz (zip) archive")
    try:
        with np.load(path, allow_pickle=False) as z:
            head = json.loads(z["header"].tobytes())
    except (OSError, ValueError, KeyError, zipfile.BadZipFile, UnicodeDecodeError) as exc:
        raise refuse(f"no readable header ({exc})") from None
    if not isinstance(head, dict) or head.get("format") != FORMAT:
        raise refuse(f"format {head.get('format') if isinstance(head, dict) else None}")
    kinds = dict(rows=int, schedule=list, exact=bool, arrays=dict, none=list)
    bad = [k for k, kind in kinds.items() if not isinstance(head.get(k), kind)]
    if not bad and (len(head["schedule"]) != 3 or not all(isinstance(v, (int, float)) for v in head["schedule"])):
        bad = ["schedule"]
    if not bad and not all(isinstance(v, list) and len(v) == 3 for v in head["arrays"].values()):
        bad = ["arrays"]
    if bad:
        raise refuse(f"header fields {bad} malformed")
    return head


def load(path, model) -> dict:
    """Restore ``model`` from a checkpoint; returns it (``rows``, ``schedule``, ``exact``). Checks
    everything before restoring anything: the header (:func:`header`), that the archive holds the
    arrays it lists with their dtype and shape, and that the model's part has exactly the keys, and
    the dtypes and shapes, of the model's own state (``model.state(material=False)``); ``ValueError``
    naming the file and what is wrong otherwise. The material's ``restore`` checks its part."""
    head = header(path)
    layout = head["arrays"]

    def refuse(why):
        return ValueError(f"resume: {path}: {why}; not loaded")
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files if k != "header"}
    except (OSError, ValueError, zipfile.BadZipFile) as exc:   # ValueError: e.g. an object (pickled) array
        raise refuse(f"unreadable ({exc})") from None
    if set(arrays) != set(layout):
        raise refuse(f"arrays {sorted(set(arrays) ^ set(layout))} in the archive or in its header only")
    state = {}
    for key, a in sorted(arrays.items()):
        dtype, shape, is_array = layout[key]
        if a.dtype.str != dtype or list(a.shape) != shape:
            raise refuse(f"{key}: {a.dtype.str} {list(a.shape)}, its header says {dtype} {shape}")
        state[key] = a if is_array else a.item()
    for key in head["none"]:
        if key in state:
            raise refuse(f"{key}: both an array and None")
        state[key] = None
    expected = dict(_flatten({"model": model.state(material=False)}))
    host = {k for k in state if not k.startswith("model/material/")}
    if host != set(expected):
        raise refuse(f"the model's part has keys {sorted(host ^ set(expected))} it should not have or lacks")
    for key, value in expected.items():
        got = state[key]
        if isinstance(value, np.ndarray):
            if not isinstance(got, np.ndarray) or got.dtype != value.dtype or got.shape != value.shape:
                raise refuse(f"{key}: {np.asarray(got).dtype} {np.shape(got)}, the model's is "
                             f"{value.dtype} {value.shape}")
        elif type(got) is not type(value):
            raise refuse(f"{key}: {got!r}, the model's is a {type(value).__name__}")
    model_state = _unflatten(state, refuse)["model"]
    model_state.setdefault("material", {})
    try:
        model.restore(model_state)
    except (ValueError, KeyError) as exc:   # the material's restore: its own part (rule 7)
        raise refuse(f"the material's state: {exc}") from None
    return dict(rows=head["rows"], schedule=Schedule(*head["schedule"]), exact=head["exact"])


def _flatten(tree, prefix=""):
    """(key, leaf) pairs of a nested dict, keys joined with '/'."""
    for k, v in tree.items():
        if isinstance(v, dict):
            yield from _flatten(v, f"{prefix}{k}/")
        else:
            yield f"{prefix}{k}", v


def _unflatten(flat: dict, refuse) -> dict:
    """The nested dict of :func:`_flatten`'s pairs; ``refuse(why)`` the error where keys collide."""
    out: dict = {}
    for key, value in flat.items():
        *path, leaf = key.split("/")
        node = out
        for part in path:
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                raise refuse(f"{key}: under a leaf")
        if leaf in node:
            raise refuse(f"{key}: both a leaf and a table")
        node[leaf] = value
    return out


class Rewinds:
    """Returns to the last checkpoint when the material lost state it can rebuild (Material rule
    10, e.g. a dead DEM worker): at most ``limit`` per run or resume; each logged on stderr and in
    results.h5 (attribute ``rewinds``, a JSON list). A rewind loses at most the simulated time since
    the last checkpoint: ``every`` plus one output interval (the run writes one at its start)."""

    def __init__(self, path, writer, limit: int, log=()):
        self.path, self.writer, self.limit, self.log, self.count = path, writer, limit, list(log), 0

    def __call__(self, model, error) -> Schedule:
        """Restore ``model`` from the checkpoint and drop the rows after it; the schedule to go on with."""
        if self.count >= self.limit:
            self.log.append(dict(failed_time=model.time, failed_step=model.n_steps, error=str(error), stopped=True))
            self.writer.set_attr("rewinds", json.dumps(self.log))
            raise RuntimeError(f"{error}\n(lost again after {self.count} rewinds; [run] max_rewinds = {self.limit}: "
                               f"stopping)") from error
        self.count += 1
        entry = dict(failed_time=model.time, failed_step=model.n_steps, error=str(error))
        self.log.append(entry)   # logged before the restore, which may itself be interrupted
        print(f"rewind {self.count}/{self.limit}: {error}\n  at t = {model.time:.4f} s (step {model.n_steps}): "
              f"restarting the material from the last checkpoint", file=sys.stderr, flush=True)
        state = load(self.path, model)
        self.writer.truncate(state["rows"])
        entry.update(time=model.time, step=model.n_steps, rows=state["rows"])
        self.writer.set_attr("rewinds", json.dumps(self.log))
        print(f"  rewound to the checkpoint at t = {model.time:.4f} s (step {model.n_steps}, row {state['rows']})",
              file=sys.stderr, flush=True)
        return state["schedule"]


class SafetySignals:
    """Context manager: SIGTERM / SIGUSR1 set ``requested`` instead of killing the process, so the
    run loop can write a safety checkpoint at the end of the current step."""
    SIGNALS = (signal.SIGTERM, signal.SIGUSR1)

    def __init__(self):
        self.requested = None
        self._previous = {}

    def _handle(self, signum, frame):
        self.requested = signal.Signals(signum).name

    def __enter__(self):
        try:
            self._previous = {s: signal.signal(s, self._handle) for s in self.SIGNALS}
        except ValueError:   # not the main thread: leave signals alone
            self._previous = {}
        return self

    def __exit__(self, *exc):
        for s, handler in self._previous.items():
            signal.signal(s, handler)
