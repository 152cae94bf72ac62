"""Per-zone histories of a run as a pandas table (Debian's python3-pandas): one row per (time, zone).

Columns: ``time`` (s, from the start of the applied motion), ``record_time`` (s, the record's own),
``zone`` (0 = the bottom), ``depth`` (m below the surface, of the zone's centre), ``layer`` (its
[[layer]] name, layered columns only), every scalar per-zone dataset of results.h5 by its name
(``mean_effective_stress``, ``deviatoric_stress``, ``pore_pressure``, ``excess_pore_pressure_ratio``,
the engine's diagnostics), and from the tensors ``sigma_v`` and ``sigma_h`` (effective, Pa,
compression-positive: -s'_zz, -s'_xx), ``tau_xz`` (Pa, s'_xz as the tensor), ``axial_strain``
(-eps_zz: positive in shortening) and ``shear_strain_xz`` (2 eps_xz). ``df.attrs["units"]`` maps
each column to its unit (fvm.io.datasets).
"""
from __future__ import annotations

import json

import numpy as np

from .datasets import describe

DERIVED = {"sigma_v": "Pa", "sigma_h": "Pa", "tau_xz": "Pa", "axial_strain": "-", "shear_strain_xz": "-"}


def to_dataframe(data: dict):
    """The tidy table of a run's per-zone histories from ``fvm.read`` (``fvm.io.results.read``)."""
    import pandas as pd

    t = np.asarray(data["time"])
    n, nz = len(t), data["mesh/zone_centroids"].shape[0]
    depth = data["mesh/nodes"][:, 2].max() - data["mesh/zone_centroids"][:, 2]
    offset = float(data.get("attrs", {}).get("record_time_offset", 0.0))
    cols = {"time": np.repeat(t, nz), "record_time": np.repeat(t + offset, nz), "zone": np.tile(np.arange(nz), n),
            "depth": np.tile(depth, n)}
    layers = data.get("attrs", {}).get("layers")
    if layers:
        names = np.empty(nz, object)
        for la in json.loads(layers):
            names[(depth >= la["top"]) & (depth < la["bottom"])] = la["name"]
        cols["layer"] = np.tile(names, n)
    units = {"time": "s", "record_time": "s", "zone": "-", "depth": "m", "layer": ""}
    for key, value in data.items():
        if key.startswith("zones/") and np.ndim(value) == 2 and np.shape(value) == (n, nz):
            name = key.split("/", 1)[1]
            cols[name] = np.asarray(value, float).ravel()
            units[name] = describe(key)["units"]
    s, e = data["zones/effective_stress"], data["zones/strain"]
    cols.update(sigma_v=-s[..., 2, 2].ravel(), sigma_h=-s[..., 0, 0].ravel(), tau_xz=s[..., 0, 2].ravel(),
                axial_strain=-e[..., 2, 2].ravel(), shear_strain_xz=2 * e[..., 0, 2].ravel())
    units.update(DERIVED)
    df = pd.DataFrame(cols)
    df.attrs["units"] = {k: units.get(k, "") for k in df.columns}
    return df
