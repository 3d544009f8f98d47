"""Solid primitives an object is made of: boxes and cylinders, each placed by a rigid transform.

Both are exact MuJoCo collision primitives, so simulation, planning and the point cloud share
one geometry. Every part knows its volume, its own inertia, its object-frame bounding box and a
watertight mesh; ``ObjectModel`` combines them.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
import trimesh

from collabot.errors import ConfigError

CYLINDER_SECTIONS = 32  # polygon sides of a cylinder's mesh: volume within 0.7 % of the true cylinder

_IDENTITY = np.eye(3)
_IDENTITY.setflags(write=False)


def _checked_vector(name: str, field: str, value: np.ndarray) -> np.ndarray:
    vector = np.asarray(value, dtype=float)
    if vector.shape != (3,) or not np.all(np.isfinite(vector)):
        raise ConfigError(f"part {name!r}: expected 3 finite numbers, got {value!r}", field=field)
    return vector


def _checked_rotation(name: str, value: np.ndarray | None) -> np.ndarray:
    if value is None:
        return _IDENTITY
    R = np.asarray(value, dtype=float)
    if R.shape != (3, 3) or not np.allclose(R.T @ R, np.eye(3), atol=1e-9) or np.linalg.det(R) < 0:
        raise ConfigError(f"part {name!r}: rotation must be a proper (3, 3) rotation matrix", field="rotation")
    return R


def _checked_positive(name: str, field: str, value: float) -> float:
    if not (np.isfinite(value) and value > 0.0):
        raise ConfigError(f"part {name!r}: must be positive, got {float(value):.6g}", field=field)
    return float(value)


def _rotated_inertia(R: np.ndarray, principal: np.ndarray) -> np.ndarray:
    return R @ np.diag(principal) @ R.T


def _transform(R: np.ndarray, p: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = p
    return T


@dataclass(frozen=True)
class BoxPart:
    """One solid box.

    Attributes:
        name: unique within its object (becomes the MuJoCo geom name).
        center: (3,) box centre [m] in the object frame.
        half_size: (3,) half extents [m] along the box's own axes.
        rotation: (3, 3) ``R_o_p``, the box axes in the object frame; identity (axis-aligned) by default.
    """

    name: str
    center: np.ndarray
    half_size: np.ndarray
    rotation: np.ndarray | None = None  # None means identity; always a (3, 3) array after construction

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _checked_vector(self.name, "center", self.center))
        half = _checked_vector(self.name, "half_size", self.half_size)
        for h in half:
            _checked_positive(self.name, "half_size", h)
        object.__setattr__(self, "half_size", half)
        object.__setattr__(self, "rotation", _checked_rotation(self.name, self.rotation))

    @property
    def volume(self) -> float:
        """Volume [m³]."""
        return float(np.prod(2.0 * self.half_size))

    @property
    def half_extents(self) -> np.ndarray:
        """(3,) half extents [m] of the object-frame axis-aligned bounding box (exact for a box)."""
        return np.abs(self.rotation) @ self.half_size

    @property
    def aabb(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper), each (3,) [m]: the axis-aligned bounding box in the object frame."""
        half = self.half_extents
        return self.center - half, self.center + half

    def inertia(self, mass: float) -> np.ndarray:
        """(3, 3) inertia [kg m²] of the solid box of ``mass`` [kg] about its centre, object axes."""
        a, b, c = 2.0 * self.half_size
        principal = mass / 12.0 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])
        return _rotated_inertia(self.rotation, principal)

    def mesh(self) -> trimesh.Trimesh:
        """Watertight box mesh in the object frame."""
        return trimesh.creation.box(extents=2.0 * self.half_size, transform=_transform(self.rotation, self.center))

    def translated(self, offset: np.ndarray) -> BoxPart:
        """The same box moved by ``offset`` (3,) [m]."""
        return dataclasses.replace(self, center=self.center + offset)


@dataclass(frozen=True)
class CylinderPart:
    """One solid cylinder whose axis is the part's z axis.

    Attributes:
        name: unique within its object.
        center: (3,) centre of the axis [m] in the object frame.
        radius: [m].
        half_height: half the length along the axis [m].
        rotation: (3, 3) ``R_o_p``; its third column is the axis in the object frame (identity: vertical).
    """

    name: str
    center: np.ndarray
    radius: float
    half_height: float
    rotation: np.ndarray | None = None  # None means identity; always a (3, 3) array after construction

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _checked_vector(self.name, "center", self.center))
        object.__setattr__(self, "radius", _checked_positive(self.name, "radius", self.radius))
        object.__setattr__(self, "half_height", _checked_positive(self.name, "half_height", self.half_height))
        object.__setattr__(self, "rotation", _checked_rotation(self.name, self.rotation))

    @classmethod
    def between(cls, name: str, start: np.ndarray, end: np.ndarray, radius: float) -> CylinderPart:
        """Round rod of ``radius`` [m] whose axis runs from ``start`` to ``end`` (3,) [m] (rungs, splayed legs)."""
        start, end = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
        axis = end - start
        length = float(np.linalg.norm(axis))
        if length <= 0.0:
            raise ConfigError(f"part {name!r}: rod ends coincide", field="half_height")
        return cls(name, (start + end) / 2.0, radius, length / 2.0, _rotation_taking_z_to(axis / length))

    @property
    def axis(self) -> np.ndarray:
        """(3,) unit axis in the object frame."""
        return self.rotation[:, 2]

    @property
    def volume(self) -> float:
        """Volume [m³] of the true cylinder (its mesh is a 32-gon prism, 0.6 % smaller)."""
        return float(np.pi * self.radius**2 * 2.0 * self.half_height)

    @property
    def half_extents(self) -> np.ndarray:
        """(3,) half extents [m] of the object-frame bounding box of the true cylinder."""
        a = self.axis
        return self.radius * np.sqrt(np.clip(1.0 - a * a, 0.0, 1.0)) + self.half_height * np.abs(a)

    @property
    def aabb(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper), each (3,) [m]: the axis-aligned bounding box in the object frame."""
        half = self.half_extents
        return self.center - half, self.center + half

    def inertia(self, mass: float) -> np.ndarray:
        """(3, 3) inertia [kg m²] of the solid cylinder of ``mass`` [kg] about its centre, object axes."""
        r2, length = self.radius**2, 2.0 * self.half_height
        across = mass * (3.0 * r2 + length * length) / 12.0
        return _rotated_inertia(self.rotation, np.array([across, across, mass * r2 / 2.0]))

    def mesh(self) -> trimesh.Trimesh:
        """Watertight prism of ``CYLINDER_SECTIONS`` sides in the object frame."""
        return trimesh.creation.cylinder(radius=self.radius, height=2.0 * self.half_height,
                                         sections=CYLINDER_SECTIONS, transform=_transform(self.rotation, self.center))

    def translated(self, offset: np.ndarray) -> CylinderPart:
        """The same cylinder moved by ``offset`` (3,) [m]."""
        return dataclasses.replace(self, center=self.center + offset)


class Part(Protocol):
    """What every stage may ask of a part (``BoxPart`` and ``CylinderPart`` provide it)."""

    name: str
    center: np.ndarray  # (3,) [m], object frame
    rotation: np.ndarray  # (3, 3) R_o_p

    @property
    def volume(self) -> float: ...

    @property
    def half_extents(self) -> np.ndarray: ...

    @property
    def aabb(self) -> tuple[np.ndarray, np.ndarray]: ...

    def inertia(self, mass: float) -> np.ndarray: ...

    def mesh(self) -> trimesh.Trimesh: ...

    def translated(self, offset: np.ndarray) -> Part: ...


def part_from_fields(data: Mapping[str, Any]) -> BoxPart | CylinderPart:
    """A part from its JSON fields: a cylinder if it has a ``radius``, else a box.

    Artifacts written before parts could turn have no ``rotation``; they read as axis-aligned.
    """
    fields = dict(data)
    kind = CylinderPart if "radius" in fields else BoxPart
    known = {f.name for f in dataclasses.fields(kind)}
    unknown = sorted(set(fields) - known)
    if unknown:
        raise ConfigError(f"part {fields.get('name')!r}: unknown fields {', '.join(unknown)}", field="parts")
    return kind(**fields)


def _rotation_taking_z_to(axis: np.ndarray) -> np.ndarray:
    """A rotation whose third column is the unit vector ``axis`` (3,) (the spin about it is irrelevant)."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(axis[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, axis)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(axis, x), axis])
