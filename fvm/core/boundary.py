"""Boundary conditions, each a named object that applies itself to a :class:`fvm.core.model.Model`
(the contract: :class:`fvm.core.protocol.Condition`).

``apply(model)`` registers a condition once through the model's boundary methods: fixities
(``fix``, ``release``), ties (``tie_nodes``), dashpots (``add_dashpot``), constant forces
(``add_load``); conditions with a time history join the step through ``add_history``: a
``ForceHistory`` (``add_force(external, time)`` at the start of every step) or a
``VelocityHistory`` (``impose(v_new, v_old, time, dt)`` after the velocity update).
Directions are 0, 1, 2 (x, y, z) or letters. Velocities in m/s, stresses in Pa (pressure
compression positive), forces in N.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

AXES = {"x": 0, "y": 1, "z": 2, 0: 0, 1: 1, 2: 2}


def axis_index(direction) -> int:
    try:
        return AXES[direction]
    except (KeyError, TypeError):
        raise ValueError(f"boundary: direction must be x, y or z, got {direction!r}") from None


def face_normals_areas(nodes: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit normals (right-hand rule of the face node order) and areas of planar quads/triangles."""
    p = nodes[faces]
    if faces.shape[1] == 4:
        cross = np.cross(p[:, 2] - p[:, 0], p[:, 3] - p[:, 1])
    else:
        cross = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    area = 0.5 * np.linalg.norm(cross, axis=1)
    return cross / (2.0 * area[:, None]), area


def outward_normals(nodes, faces, inside) -> tuple[np.ndarray, np.ndarray]:
    """Unit normals of ``faces`` oriented away from the point ``inside``, and areas (m^2)."""
    normal, area = face_normals_areas(nodes, faces)
    flip = np.einsum("ij,ij->i", normal, nodes[faces].mean(1) - inside) < 0
    normal[flip] *= -1
    return normal, area


def lumped_face_vectors(nodes, faces, inside, weights=None) -> np.ndarray:
    """Per-node share of weight * area * outward normal of ``faces`` [nn, 3] (weights per face)."""
    normal, area = outward_normals(nodes, faces, inside)
    w = area if weights is None else area * np.asarray(weights, float)
    out = np.zeros_like(nodes)
    share = normal * w[:, None] / faces.shape[1]
    for k in range(faces.shape[1]):
        np.add.at(out, faces[:, k], share)
    return out


@dataclass
class Fixed:
    """Zero velocity of ``nodes`` along ``directions``."""
    nodes: np.ndarray
    directions: tuple = ("x", "y", "z")

    def apply(self, model):
        model.fix(self.nodes, [axis_index(d) for d in self.directions])


@dataclass
class NodalHistory:
    """A velocity condition on ``nodes`` along ``direction``: ``impose`` sets v(t + dt/2) there
    after every velocity update (subclasses say from what)."""
    nodes: np.ndarray
    direction: str

    def __post_init__(self):
        self.nodes, self.axis = np.asarray(self.nodes), axis_index(self.direction)

    def apply(self, model):
        model.add_history(self)


@dataclass
class PrescribedVelocity(NodalHistory):
    """Velocity history v(t) (m/s) of ``nodes`` along ``direction`` (a rigid base):
    v(t + dt/2) = velocity(t + dt/2)."""
    velocity: Callable[[float], float]

    def impose(self, v_new, v_old, time, dt):
        v_new[self.nodes, self.axis] = self.velocity(time + 0.5 * dt)


@dataclass
class PrescribedAcceleration(NodalHistory):
    """Acceleration history a(t) (m/s^2) of ``nodes`` along ``direction``, integrated by the
    scheme itself: v(t + dt/2) = v(t - dt/2) + dt a(t) (no state outside the model's velocities)."""
    acceleration: Callable[[float], float]

    def impose(self, v_new, v_old, time, dt):
        v_new[self.nodes, self.axis] = v_old[self.nodes, self.axis] + dt * self.acceleration(time)


@dataclass
class Pressure:
    """Constant total normal stress ``pressure`` (Pa, compression positive; a scalar or one value
    per face) on boundary ``faces``."""
    faces: np.ndarray
    pressure: float

    def apply(self, model):
        p = np.broadcast_to(np.asarray(self.pressure, float), (len(self.faces),))
        model.add_load(-lumped_face_vectors(model.x, self.faces, model.x.mean(0), p))


@dataclass
class Tied:
    """Nodes of each group move together along ``axes`` (equal displacement components), e.g. the
    levels of a 1-D column (all axes), or a rigid frictionless platen (its normal axis only)."""
    groups: list
    axes: tuple = ("x", "y", "z")

    def apply(self, model):
        axes = [axis_index(a) for a in self.axes]
        for g in self.groups:
            model.tie_nodes(np.asarray(g), axes)


@dataclass
class CompliantBase:
    """Lysmer-Kuhlemeyer dashpots on ``faces`` for an elastic half-space (density kg/m3, wave
    speeds m/s), with an outcrop velocity history along ``direction`` applied as the stress
    rho c v_outcrop(t) (= 2 rho c v_incident), added at the start of every step. Other directions
    get their dashpots only."""
    faces: np.ndarray
    density: float
    vp: float
    vs: float
    direction: str | None = None
    outcrop_velocity: Callable[[float], float] | None = None

    def apply(self, model):
        area_vec = lumped_face_vectors(model.x, self.faces, model.x.mean(0))
        area = np.linalg.norm(area_vec, axis=1)
        normal_axis = int(np.argmax(np.abs(area_vec).sum(0)))
        for d in range(3):
            c = self.density * (self.vp if d == normal_axis else self.vs)
            model.add_dashpot(d, c * area)
        if self.outcrop_velocity is not None:
            self.axis = axis_index(self.direction)
            c = self.density * (self.vp if self.axis == normal_axis else self.vs)
            self.loaded_nodes = np.nonzero(area > 0)[0]
            self.coefficient = c * area[self.loaded_nodes]   # rho c A per node (N s/m)
            model.add_history(self)

    def add_force(self, external, time):
        external[self.loaded_nodes, self.axis] += self.coefficient * self.outcrop_velocity(time)


@dataclass
class Reactions:
    """Free ``nodes`` and hold them by the reactions they carry now, as constant forces (N): a fixed
    base's static reactions, kept when a compliant base replaces it."""
    nodes: np.ndarray

    def apply(self, model):
        reaction = -(model.internal_force + model.mass[:, None] * model.gravity + model.external_force)
        model.add_load(reaction[self.nodes], self.nodes)
        model.release(self.nodes)


def column_levels(mesh) -> list[np.ndarray]:
    """Node groups of equal elevation (for :class:`Tied` in 1-D columns)."""
    z = np.round(mesh.nodes[:, 2] / (np.ptp(mesh.nodes[:, 2]) or 1.0), 9)
    return [np.nonzero(z == level)[0] for level in np.unique(z)]
