"""One-dimensional consolidation of an elastic column on the host (Terzaghi's test of the flow).

The column (square zones of side H / n) has its sides fixed laterally and its base fixed and
impermeable; its top is drained (p = 0) and loaded by ``load`` (Pa, compression). No gravity:
pore pressures are the excess. The load is applied with the flow held (undrained response, local
damping to equilibrium), then the flow runs with local damping keeping the skeleton quasi-static.
"""
from __future__ import annotations

import numpy as np

from ..core.boundary import Fixed, Pressure
from ..core.damping import LocalDamping
from ..core.flow import Drained, Flow
from ..core.mesh import column
from ..core.model import Model
from ..material import LinearElastic


def oedometer(n_zones, height, young, poisson, biot_modulus, permeability, density=2000.0):
    """(model, flow, E_oed in Pa) of the drained-top, laterally fixed column, unloaded."""
    dz = height / n_zones
    mesh = column(n_zones, (dz, dz, dz))
    material = LinearElastic.from_young(young, poisson)
    flow = Flow(mesh, biot_modulus, 1.0, permeability)
    model = Model(mesh, material, density, gravity=(0, 0, 0), hydro=flow, damping=LocalDamping(0.8))
    model.add(Fixed(np.arange(mesh.n_nodes), ("x", "y")), Fixed(mesh.node_sets["zmin"]),
              Drained(mesh.face_sets["zmax"], 0.0))
    model.initialize(np.zeros((n_zones, 3, 3)), np.zeros(n_zones))
    return model, flow, float(material.bulk_modulus + 4 * material.shear_modulus / 3)


def settle(model, ratio=1e-8, max_steps=40_000):
    """Step until the unbalanced-force ratio, checked every 100 steps, is below ``ratio``
    (RuntimeError after ``max_steps``)."""
    first = model.n_steps

    def balanced(m) -> bool:
        return (m.n_steps - first) % 100 == 0 and m.unbalanced_force_ratio() < ratio

    model.run(np.inf, steps=max_steps // 100 * 100, stop=balanced)
    if not balanced(model):
        raise RuntimeError(f"consolidation: no equilibrium, ratio {model.unbalanced_force_ratio():.2e}")


def consolidate(n_zones, height=10.0, young=50e6, poisson=0.3, biot_modulus=1e8, permeability=1.5e-3,
                load=100e3, until=1.0) -> dict:
    """The consolidation up to the time factor ``until``: per step the time factor
    T_v = c_v t / H^2 (c_v = k / (gamma_w (1/M + 1/E_oed))), the degree of consolidation from the
    mean excess pore pressure (``u_pressure``) and from the settlement (``u_settlement``, between
    the closed-form undrained and drained settlements), plus the undrained state."""
    model, flow, e_oed = oedometer(n_zones, height, young, poisson, biot_modulus, permeability)
    model.add(Pressure(model.mesh.face_sets["zmax"], load))
    flow.flowing = False
    settle(model)
    p0 = float(flow.pore_pressure.mean())
    top = model.mesh.node_sets["zmax"][0]
    s0, s_end = float(-model.u[top, 2]), load * height / e_oed
    s_undrained = load * height / (e_oed + biot_modulus)
    cv = permeability / (flow.gamma_w * (1 / biot_modulus + 1 / e_oed))
    flow.flowing = True
    t0, rows = model.time, []
    model.run(t0 + until * height ** 2 / cv + 2 * model.dt, lambda m: rows.append(
        (cv * (m.time - t0) / height ** 2, 1 - flow.pore_pressure.mean() / p0,
         (-m.u[top, 2] - s_undrained) / (s_end - s_undrained))))
    tv, u_p, u_s = np.array(rows).T
    return dict(time_factor=tv, u_pressure=u_p, u_settlement=u_s, p0=p0, settlement0=s0, e_oed=e_oed, cv=cv,
                steps=len(rows), ratio=model.dt / flow.diffusion_limit())
