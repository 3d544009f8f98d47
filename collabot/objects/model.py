"""The object model shared by perception, grasping, planning and simulation.

An object is a rigid union of boxes in its own frame (origin on the floor below the footprint's
centre, z up). Boxes are exact MuJoCo collision primitives, so simulation and planning see the
same geometry as the point cloud, and mass properties follow from one uniform density.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field

import numpy as np
import trimesh


@dataclass(frozen=True)
class BoxPart:
    """One solid box: ``center`` (3,) [m] and ``half_size`` (3,) [m] in the object frame, axis-aligned."""

    name: str
    center: np.ndarray
    half_size: np.ndarray

    @property
    def volume(self) -> float:
        return float(np.prod(2.0 * self.half_size))


@dataclass(frozen=True)
class ObjectModel:
    """A large object with its physical properties.

    Attributes:
        id: stable identifier derived from the parameters.
        category: e.g. ``"table"``.
        parts: the boxes the object is made of.
        mass: total mass [kg].
        friction: sliding friction coefficient of its surfaces.
        source: ``procedural:<digest>`` or ``shapenet:<id>``.
        params: the sampled family parameters (for reports).
    """

    id: str
    category: str
    parts: tuple[BoxPart, ...]
    mass: float
    friction: float
    source: str
    params: dict = field(default_factory=dict)

    @property
    def density(self) -> float:
        """Uniform density [kg/m³] that gives ``mass`` over all parts."""
        return self.mass / sum(part.volume for part in self.parts)

    @property
    def center_of_mass(self) -> np.ndarray:
        """(3,) centre of mass [m] in the object frame."""
        volumes = np.array([part.volume for part in self.parts])
        centers = np.array([part.center for part in self.parts])
        return volumes @ centers / volumes.sum()

    @property
    def inertia(self) -> np.ndarray:
        """(3, 3) inertia tensor [kg m²] about the centre of mass, in the object frame."""
        com, rho = self.center_of_mass, self.density
        total = np.zeros((3, 3))
        for part in self.parts:
            m = rho * part.volume
            a, b, c = 2.0 * part.half_size
            own = m / 12.0 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])
            d = part.center - com
            total += own + m * (np.dot(d, d) * np.eye(3) - np.outer(d, d))
        return total

    def mesh(self) -> trimesh.Trimesh:
        """Surface mesh: the parts' boxes concatenated (each box is watertight)."""
        boxes = [
            trimesh.creation.box(extents=2.0 * part.half_size, transform=_translation(part.center))
            for part in self.parts
        ]
        return trimesh.util.concatenate(boxes)


def _translation(p: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = p
    return T


def parameter_digest(params: dict) -> str:
    """Short stable digest of a parameter dict (rounded to 0.1 mm / 1 g so floats hash stably)."""
    canonical = json.dumps({k: round(float(v), 4) for k, v in sorted(params.items())}, sort_keys=True)
    return hashlib.sha256(canonical.encode()).hexdigest()[:12]
