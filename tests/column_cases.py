"""The seismic column built through the config path for any engine (shared by column tests)."""
import tomllib

import numpy as np

from conftest import REPO
from fvm.spec import config
from fvm.core.boundary import PrescribedVelocity
from fvm.site.column import build_model

# the embedded default DEM column's [material] table as TOML lines: the tests' REVs are its REVs
# (same packings through the cache, `make run` and the tests share them)
DEM_MATERIAL = "\n".join(f"{k} = {v!r}" for k, v in
                          tomllib.loads((REPO / "configs/column_default_dem.toml").read_text())["material"].items())

BASE = """
[run]
engine = "{engine}"
duration = 1.0
[mesh]
zones = {zones}
zone_size = [1.0, 1.0, {dz}]
[soil]
density = 1950.0
k0 = 0.5
[material]
{material}
[water]
table = {height}
biot_modulus = {biot_modulus}
[boundary]
lateral = "{lateral}"
"""


def column_config(engine, material, extra="", zones=10, height=10.0, biot_modulus=2e9, lateral="pressure"):
    text = BASE.format(engine=engine, material=material, zones=zones, dz=height / zones, height=height,
                       biot_modulus=biot_modulus, lateral=lateral) + extra
    return config.parse(__import__("tomllib").loads(text), text=text)


def equilibrated_column(c):
    model = build_model(c)
    model.solve_equilibrium(c.equilibrium.ratio, c.equilibrium.max_steps)
    return model


def p_wave_arrival(model, amplitude=1e-4, transits=4.0, constrained_modulus=None):
    """Send a small Gaussian vertical velocity pulse (1/transits of the travel time) up from the
    base; return (measured, predicted) travel times (s), predicted zone by zone from the skeleton's
    constrained modulus (Pa, [nz]; default K + 4G/3 from the engine's ``moduli()``) plus the water's."""
    if constrained_modulus is None:
        bulk, shear = model.material.moduli()
        constrained_modulus = bulk + 4 * shear / 3
    M = constrained_modulus + (0 if model.hydro is None else model.hydro.extra_p_modulus())
    heights = np.diff(np.unique(model.mesh.nodes[:, 2]))
    predicted = float(np.sum(heights / np.sqrt(M / model.density)))
    frequency = transits / predicted
    t0 = 2.0 / frequency
    base = model.mesh.node_sets["zmin"]
    model.add(PrescribedVelocity(base, "z", lambda t: amplitude * np.exp(-0.5 * ((t - t0) * np.pi * frequency) ** 2)))
    top = model.mesh.node_sets["zmax"]
    start_time = model.time
    times, vel = [], []
    while model.time - start_time < t0 + 1.5 * predicted:
        model.step()
        times.append(model.time - start_time - 0.5 * model.dt)
        vel.append(model.v[top, 2].mean())
    times, vel = np.array(times), np.array(vel)
    i = int(np.argmax(vel))
    if 0 < i < len(vel) - 1:  # vertex of the parabola through the three samples around the peak
        a, b, c = vel[i - 1:i + 2]
        peak = times[i] + 0.5 * (a - c) / (a - 2 * b + c) * (times[i + 1] - times[i])
    else:
        peak = times[i]
    return peak - t0, predicted
