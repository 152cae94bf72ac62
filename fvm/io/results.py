"""Results: one HDF5 file, appended in blocks so a killed run leaves a readable file.

Layout (SI units; stress tension-positive, p' and q compression-positive):

    /                        attrs: format, created, software (JSON), config (TOML text)
    /mesh/nodes [nn,3] m, /mesh/hexahedra [nh,8], /mesh/tetrahedra [nt,4],
    /mesh/zone_centroids [nz,3] m, /mesh/zone_volumes [nz] m3
    /time [n] s              the time of every quantity in the row (Model.state_time: the stress
                             and acceleration of a step, velocity and displacement interpolated to it)
    /nodes/ids [k]                         recorded nodes (indices into /mesh/nodes)
    /nodes/acceleration|velocity|displacement [n,k,3]   m/s2, m/s, m
    /zones/effective_stress [n,nz,3,3] Pa   /zones/strain [n,nz,3,3] (-)
    /zones/pore_pressure [n,nz] Pa          /zones/mean_effective_stress [n,nz] Pa (p')
    /zones/deviatoric_stress [n,nz] Pa (q)  /zones/<diagnostic> [n,nz] or [n,nz,...] (the engine's
                             Diagnostics; with [output] microstructure also docs/microstructure.md's)
    /zones/excess_pore_pressure_ratio [n,nz] (-)  r_u = (p - p_ref) / sigma'_v,ref (with water;
                             NaN where sigma'_v,ref <= 0), the references being the first row's:
    /reference/pore_pressure [nz] Pa, /reference/vertical_effective_stress [nz] Pa (compression +)
    /zones/darcy_flux [n,nz,3] m/s          zone Darcy velocity (drainage = "flow" only)
    /input/time [m] s, /input/acceleration [m] m/s2   (the applied motion)

Each block is written by opening the file, appending and closing it, so the file on disk is
consistent between blocks. Every dataset carries ``units``, ``sign`` and ``description``
attributes (fvm.io.datasets, docs/results.md).
"""
from __future__ import annotations

import datetime
import json
import platform
import time as _time
from pathlib import Path

import h5py
import numpy as np

from ..material.measures import deviatoric_stress, mean_stress
from .datasets import describe

FORMAT = "geomultiscale-results/1"


def software_versions() -> dict:
    import scipy

    from importlib import metadata
    try:
        version = metadata.version("geomultiscale")
    except metadata.PackageNotFoundError:   # run from a checkout that was never pip-installed
        version = "unknown"
    versions = {"geomultiscale": version, "python": platform.python_version(), "numpy": np.__version__,
                "scipy": scipy.__version__, "h5py": h5py.__version__, "platform": platform.platform()}
    try:
        import numba
        versions["numba"] = numba.__version__
    except ImportError:
        pass
    return versions


class ResultsWriter:
    def __init__(self, path, mesh, history_nodes, config_text: str = "", extra_versions=None,
                 flush_rows: int = 200, flush_seconds: float = 10.0, attrs: dict | None = None):
        self._buffer(path, history_nodes, flush_rows, flush_seconds)
        with h5py.File(self.path, "w") as f:
            f.attrs["format"] = FORMAT
            f.attrs["created"] = datetime.datetime.now(datetime.timezone.utc).isoformat()
            f.attrs["software"] = json.dumps({**software_versions(), **(extra_versions or {})})
            f.attrs["config"] = config_text
            for key, value in (attrs or {}).items():
                f.attrs[key] = value
            g = f.create_group("mesh")
            g["nodes"], g["hexahedra"], g["tetrahedra"] = mesh.nodes, mesh.hexes, mesh.tetras
            g["zone_centroids"], g["zone_volumes"] = mesh.zone_centroids(), mesh.zone_volumes()
            f["nodes/ids"] = self.history_nodes
            f.create_dataset("time", (0,), maxshape=(None,), dtype="f8", chunks=(1024,))
            annotate(f)

    @classmethod
    def reopen(cls, path, history_nodes, flush_rows: int = 200, flush_seconds: float = 10.0):
        """Append to an existing results file (resume)."""
        self = cls.__new__(cls)
        self._buffer(path, history_nodes, flush_rows, flush_seconds)
        if not self.path.is_file():
            raise FileNotFoundError(f"results: {self.path} not found")
        return self

    def _buffer(self, path, history_nodes, flush_rows, flush_seconds):
        self.path, self.history_nodes = Path(path), np.asarray(history_nodes, int)
        self.flush_rows, self.flush_seconds = flush_rows, flush_seconds
        self._rows: list[dict] = []
        self._last_flush = _time.monotonic()
        self._reference = None

    def _reference_state(self, model):
        """(p_ref, sigma'_v,ref) of r_u: read back from the file, else the model's current state, written."""
        if self._reference is None:
            with h5py.File(self.path, "a") as f:
                if "reference" not in f:
                    f["reference/pore_pressure"] = np.array(model.pore_pressure(), float)
                    f["reference/vertical_effective_stress"] = -model.effective_stress[:, 2, 2]
                    annotate(f)
                self._reference = (f["reference/pore_pressure"][()], f["reference/vertical_effective_stress"][()])
        return self._reference

    def write_input(self, time, acceleration):
        with h5py.File(self.path, "a") as f:
            f["input/time"], f["input/acceleration"] = np.asarray(time), np.asarray(acceleration)
            annotate(f)

    def record(self, model, diagnostics: dict | None = None):
        k = self.history_nodes
        s = model.effective_stress
        kin = model.kinematics()
        row = {"time": model.state_time(),
               "nodes/acceleration": kin["acceleration"][k], "nodes/velocity": kin["velocity"][k],
               "nodes/displacement": kin["displacement"][k],
               "zones/effective_stress": s, "zones/strain": model.strain,
               "zones/pore_pressure": model.pore_pressure(),
               "zones/mean_effective_stress": mean_stress(s), "zones/deviatoric_stress": deviatoric_stress(s)}
        if model.hydro is not None:
            p_ref, sv_ref = self._reference_state(model)
            with np.errstate(divide="ignore", invalid="ignore"):
                row["zones/excess_pore_pressure_ratio"] = np.where(sv_ref > 0, (model.pore_pressure() - p_ref) / sv_ref,
                                                                   np.nan)
            if hasattr(model.hydro, "darcy_velocity"):
                row["zones/darcy_flux"] = model.hydro.darcy_velocity(model.gravity)
        for name, value in (diagnostics or {}).items():
            row[f"zones/{name}"] = value
        self._rows.append({key: np.array(val, copy=True) for key, val in row.items()})
        if len(self._rows) >= self.flush_rows or _time.monotonic() - self._last_flush > self.flush_seconds:
            self.flush()

    def flush(self):
        if not self._rows:
            return
        with h5py.File(self.path, "a") as f:
            n0 = f["time"].shape[0]
            for key in self._rows[0]:
                block = np.stack([r[key] for r in self._rows])
                if key not in f:
                    f.create_dataset(key, (0,) + block.shape[1:], maxshape=(None,) + block.shape[1:],
                                     dtype="f8", chunks=(min(256, max(1, 2**20 // max(1, block[0].size * 8))),)
                                     + block.shape[1:])
                    f[key].attrs.update(describe(key))
                ds = f[key]
                ds.resize(n0 + len(block), axis=0)
                ds[n0:] = block
        self._rows.clear()
        self._last_flush = _time.monotonic()

    def truncate(self, n_rows: int):
        """Drop rows after ``n_rows`` (used by resume to return to a checkpoint)."""
        self._rows.clear()
        with h5py.File(self.path, "a") as f:
            for key in list(_time_series_keys(f)):
                f[key].resize(min(n_rows, f[key].shape[0]), axis=0)

    def set_attr(self, name: str, value):
        """Set a file attribute (e.g. the run's rewinds, as JSON)."""
        with h5py.File(self.path, "a") as f:
            f.attrs[name] = value

    def close(self):
        self.flush()


def annotate(f):
    """Give every dataset of the open file ``f`` without them its ``units``, ``sign`` and
    ``description`` attributes (fvm.io.datasets; docs/results.md)."""
    f.visititems(lambda name, obj: obj.attrs.update(describe(name))
                 if isinstance(obj, h5py.Dataset) and "units" not in obj.attrs else None)


def _time_series_keys(f):
    yield "time"
    for group in ("nodes", "zones"):
        if group in f:
            for name, ds in f[group].items():
                if name != "ids":
                    yield f"{group}/{name}"


def n_rows(path) -> int:
    with h5py.File(path, "r") as f:
        return int(f["time"].shape[0])


def read(path) -> dict:
    """All datasets of a results file as numpy arrays, keyed by their HDF5 path."""
    out = {}
    with h5py.File(path, "r") as f:
        f.visititems(lambda name, obj: out.__setitem__(name, obj[()]) if isinstance(obj, h5py.Dataset) else None)
        out["attrs"] = dict(f.attrs)
    return out


def shaking_direction(data: dict) -> int:
    """Axis (0, 1, 2) of the input motion: [motion] direction of the run's config, else the axis of
    the largest recorded nodal acceleration."""
    import tomllib

    try:
        return "xyz".index(tomllib.loads(data["attrs"]["config"])["motion"].get("direction", "x"))
    except (KeyError, ValueError, tomllib.TOMLDecodeError):
        return int(np.argmax(np.abs(data["nodes/acceleration"]).max(axis=(0, 1))))
