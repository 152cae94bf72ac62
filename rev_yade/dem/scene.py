"""One REV = one YADE scene of spheres: building, preparation servo, stepping, homogenisation.

Stress arrays are tension-positive (Pa), force-first: sigma_ij = 1/V sum f_i l_j, symmetrised on
output. Homogenised stress (paper's Eq. 4 after De Saxce et al. 2004, tension-positive form):

    sigma = contact + boundary + inertial
    contact  = 1/V sum_{sphere-sphere c} f_c (x) (x_1 - x_2)          (static Love-Weber, Eq. 2)
    boundary = 1/V sum_{sphere-wall c} f_c^p (x) (x_c - x_p)          (walls only; 0 if periodic)
    inertial = 1/V sum_p F_p (x) (x_p - x_0) = -1/V sum_p m_p (g - a_p) (x) (x_p - x_0)

with F_p the resultant contact force on sphere p (Cundall damping counted with g as a body force),
x_0 the REV centre and x_p wrapped into the periodic cell. The sum equals the boundary-traction
stress 1/V sum_{boundary c} f (x) (x_c - x_0) (walls: what the walls feel).
"""
from __future__ import annotations

from .build import Build
from .common import (BOOST_MAX_TENSOR, ENERGY_KEYS, ENGINE_TYPES, PREP_DAMPING, PREP_INERTIAL,  # noqa: F401 (the REV's names)
                     SPHERE_MASK, WORK_SAMPLE, engines, materials)
from .drive import Drive
from .measure import Measure


class Rev(Build, Drive, Measure):
    """A REV living in its own YADE scene (several per process are fine): built (`Build`), driven
    (`Drive`) and measured (`Measure`)."""
