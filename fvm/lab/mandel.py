"""Mandel's problem on the host: a 2-D drained-to-undrained check of the flow coupling.

A poroelastic strip 2a wide, squeezed between two rigid frictionless platens by a constant force
(mean stress ``load``, Pa, compression), drains through its free sides x = +-a. At loading the
response is undrained and uniform; as the sides drain they soften, the platens shed load onto the
core, and the core's pore pressure first rises above its undrained value (the Mandel-Cryer
effect) before it decays. A 1-D consolidation cannot show this: its total stress is constant.
What the test sees that Terzaghi's does not: lateral flow, lateral strain in the coupling term
alpha tr(D), and a total stress that changes with the drainage.

The host models the quarter x in [0, a], z in [0, b] in plane strain (y fixed, one zone thick):
x = 0 and z = 0 are symmetry planes (normal displacement fixed, impermeable), z = b is the platen
(the top nodes tied along z, the load on them), x = a is traction-free and drained (p = 0). No
gravity: pore pressures are the excess. Analytic solution: Mandel (1953), in the notation of
Cheng & Detournay (1988), compressible constituents through Skempton's B and the undrained
Poisson ratio.
"""
from __future__ import annotations

import numpy as np
from scipy.optimize import brentq

from ..core.boundary import Fixed, Pressure, Tied
from ..core.damping import LocalDamping
from ..core.flow import GAMMA_G, Drained, Flow
from ..core.mesh import box
from ..core.model import Model
from ..material import LinearElastic
from .consolidation import settle


class MandelSolution:
    """Analytic pore pressure p(x, t) (Pa) and platen strain (compression positive) of Mandel's
    problem for drained moduli K, G (Pa), Biot coefficient alpha, Biot modulus M (Pa), hydraulic
    conductivity k (m/s), half-width a (m) and platen stress ``load`` (Pa, compression)."""

    def __init__(self, bulk, shear, alpha, biot_modulus, permeability, half_width, load, terms=200,
                 gamma_w=1000.0 * GAMMA_G):
        self.bulk_undrained = bulk + alpha ** 2 * biot_modulus
        self.skempton = alpha * biot_modulus / self.bulk_undrained
        poisson = lambda k: (3 * k - 2 * shear) / (2 * (3 * k + shear))  # noqa: E731
        self.nu, self.nu_u = poisson(bulk), poisson(self.bulk_undrained)
        self.shear, self.a, self.load = shear, half_width, load
        mobility = permeability / gamma_w
        self.c = mobility * biot_modulus * (bulk + 4 * shear / 3) / (self.bulk_undrained + 4 * shear / 3)
        self.p0 = load * self.skempton * (1 + self.nu_u) / 3           # the undrained, uniform pressure
        slope = (1 - self.nu) / (self.nu_u - self.nu)                  # roots of tan(r) = slope r
        eps = 1e-12
        brackets = [(eps, np.pi / 2 - eps)] + [((n - 1) * np.pi + eps, (n - 0.5) * np.pi - eps)
                                               for n in range(2, terms + 1)]
        self.roots = np.array([brentq(lambda r: np.sin(r) - slope * r * np.cos(r), lo, hi) for lo, hi in brackets])
        r = self.roots
        self._den = r - np.sin(r) * np.cos(r)

    def time_factor(self, t):
        return self.c * np.asarray(t, float) / self.a ** 2

    def _decay(self, t):
        return np.exp(-np.outer(np.atleast_1d(self.time_factor(t)), self.roots ** 2))      # [nt, terms]

    def pore_pressure(self, x, t) -> np.ndarray:
        """p [nt, nx] (Pa) at positions x (m, from the centre) and times t (s) after loading."""
        r = self.roots
        shape = np.cos(np.outer(np.asarray(x, float) / self.a, r)) - np.cos(r)             # [nx, terms]
        return 2 * self.p0 * (self._decay(t) * (np.sin(r) / self._den)) @ shape.T

    def platen_strain(self, t) -> np.ndarray:
        """Vertical strain (compression positive) [nt]: undrained at t = 0, drained at t -> inf."""
        r = self.roots
        sums = self._decay(t) @ (np.sin(r) * np.cos(r) / self._den)
        return self.load / self.shear * ((1 - self.nu) / 2 - (1 - self.nu_u) * sums)


def mandel(nx=20, nz=5, half_width=1.0, height=0.25, young=50e6, poisson=0.2, biot_modulus=4e8,
           permeability=1e-4, load=100e3, times=(0.01, 0.05, 0.1, 0.5, 1.0)) -> dict:
    """Run the quarter strip: undrained loading with the flow held, then consolidation. Returns the
    zone centres' x (m), the pore pressures [len(times), nz zones] (Pa) and platen strains at the
    time factors ``times``, their analytic values, and the undrained state."""
    mesh = box(nx, 1, nz, (half_width, height / nz, height))
    material = LinearElastic.from_young(young, poisson)
    flow = Flow(mesh, biot_modulus, 1.0, permeability)
    model = Model(mesh, material, 2000.0, gravity=(0, 0, 0), hydro=flow, damping=LocalDamping(0.8))
    top = mesh.node_sets["zmax"]
    model.add(Fixed(np.arange(mesh.n_nodes), ("y",)), Fixed(mesh.node_sets["xmin"], ("x",)),
              Fixed(mesh.node_sets["zmin"], ("z",)), Tied([top], ("z",)),
              Drained(mesh.face_sets["xmax"], 0.0), Pressure(mesh.face_sets["zmax"], load))
    model.initialize(np.zeros((mesh.n_zones, 3, 3)), np.zeros(mesh.n_zones))
    exact = MandelSolution(material.bulk_modulus, material.shear_modulus, 1.0, biot_modulus, permeability,
                           half_width, load, gamma_w=flow.gamma_w)
    flow.flowing = False
    settle(model)
    p_undrained = flow.pore_pressure.copy()
    strain_undrained = float(-model.u[top[0], 2] / height)
    flow.flowing = True
    t0, targets = model.time, exact.a ** 2 * np.asarray(times, float) / exact.c
    pressures, strains, elapsed = [], [], []
    for t in targets:
        model.run(t0 + t)    # the last step ends within dt/2 of the target
        pressures.append(flow.pore_pressure.copy())
        strains.append(-model.u[top[0], 2] / height)
        elapsed.append(model.time - t0)
    x = mesh.zone_centroids()[:, 0]
    return dict(x=x, time_factor=exact.time_factor(elapsed), pore_pressure=np.array(pressures),
                platen_strain=np.array(strains), exact_pore_pressure=exact.pore_pressure(x, elapsed),
                exact_platen_strain=exact.platen_strain(elapsed), p_undrained=p_undrained,
                strain_undrained=strain_undrained, solution=exact, dt=model.dt,
                ratio=model.dt / flow.diffusion_limit())
