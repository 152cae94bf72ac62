"""What every part of a REV uses: YADE's modules, the materials, the engine list, the constants."""
from __future__ import annotations

import math
import operator

import numpy as np

from ..config import RevConfig, young_from_emod
from . import yadeenv

SPHERE_MASK = 0b1111111
XYZ = operator.itemgetter(0, 1, 2)   # a minieigen Vector3's components in one C-level call
PREP_INERTIAL = 5e-3   # inertial-number cap of the preparation servo near the goal
PREP_DAMPING = 0.6     # Cundall damping while preparing (the cache key leaves damping out)
BOOST_MAX_TENSOR = 10.0  # servo: cap of the adaptive factor on the affine moduli, full-tensor goals
WORK_SAMPLE = 8   # DEM steps between the samples of the input work (trapezoid: within 2e-5 of every step, docs)
ENERGY_KEYS = ("work_input", "dissipation_friction", "dissipation_rolling", "dissipation_damping")   # Rev.energies


def yade():
    return yadeenv.load()


def matrix3(a):
    a = np.asarray(a, float)
    return yade().Matrix3(*[float(x) for x in a.reshape(9)])


def to_numpy3(m):
    return np.array([[m[i, j] for j in range(3)] for i in range(3)])


def materials(cfg: RevConfig):
    """(grain, wall) CohFrictMat. Grain: young = pi/2 E_mod, poisson = ks/kn, alphaKr = 0.25,
    etaRoll = mu_r/2, no twist: PFC's kn, ks, kr = ks Rbar^2, Mmax = mu_r Rbar Fn for equal radii
    (unequal radii: see docs/rev_yade.md). Wall: frictionless, no rolling resistance."""
    w = yade().w
    young, nu = young_from_emod(cfg.e_mod), 1.0 / cfg.kn_ks
    grain = w.CohFrictMat(young=young, poisson=nu, frictionAngle=math.atan(cfg.mu), density=cfg.density,
                          alphaKr=0.25, alphaKtw=0.0, etaRoll=cfg.mu_r / 2, etaTwist=-1.0,
                          momentRotationLaw=True, isCohesive=False, label="grain")
    wall = w.CohFrictMat(young=young, poisson=nu, frictionAngle=0.0, density=cfg.density,
                         alphaKr=0.0, alphaKtw=0.0, etaRoll=0.0, etaTwist=-1.0,
                         momentRotationLaw=True, isCohesive=False, label="wall")
    return grain, wall


ENGINE_TYPES = ("ForceResetter", "InsertionSortCollider", "InteractionLoop", "NewtonIntegrator")   # engines()


def engines(cfg: RevConfig, damping: float | None = None):
    """The REV's engine list; Cundall damping ``damping`` (default cfg.damping).

    ``Ig2_Sphere_Sphere_ScGeom6D(updateRotations=False)``: the precomputed total twist and bending
    of ScGeom6D serve only the law's total form (``useIncrementalForm=False``) and cohesive contacts;
    the incremental form used here integrates the relative angular velocity instead, so the flag
    changes nothing in the physics (bit for bit: tests/test_rev_engine.py) and saves 15-20 % of a
    DEM step (issue 16 item 6). Scenes saved with it on (older caches) get it off at load."""
    w = yade().w
    damping = cfg.damping if damping is None else damping
    return [
        w.ForceResetter(),
        w.InsertionSortCollider([w.Bo1_Sphere_Aabb(), w.Bo1_Box_Aabb()]),
        w.InteractionLoop([w.Ig2_Sphere_Sphere_ScGeom6D(updateRotations=False), w.Ig2_Box_Sphere_ScGeom6D()],
                          [w.Ip2_CohFrictMat_CohFrictMat_CohFrictPhys()],
                          [w.Law2_ScGeom6D_CohFrictPhys_CohesionMoment(useIncrementalForm=True,
                                                                       always_use_moment_law=True)]),
        w.NewtonIntegrator(damping=damping, gravity=(0, 0, 0)),
    ]
