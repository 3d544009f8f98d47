"""The size prior of the geometric segmenter, derived from what the task says about its object.

A task names a family and the ranges of its parameters (or the episode table's), and how the
object rests at p_init (upright, or tipped onto a block by ``start.tilt_deg``). That bounds the
object a camera can see there: its highest point and its horizontal extent. The segmenter keeps
the cluster that fits those bounds, so any family of the library can be found without a hand-made
prior per category, and a table sized for six robots is found as readily as one for two.

Bounds come from the smallest and the largest object the ranges admit, each tipped by both ends
of the tilt range. Margins then admit a partial view (a robot standing between the camera and the
object hides part of it: ``EXTENT_LOW``) and a cluster that keeps a little of the floor or the
support block (``EXTENT_HIGH``, ``TOP_HIGH``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from collabot.geometry.se3 import rotation_from_vector
from collabot.objects.options import ObjectSpec
from collabot.scene.options import StartPose

SOLID_BASE_CATEGORIES = frozenset({"cabinet", "shelf", "crate", "desk"})
"""Categories whose own broad faces reach the floor (sides, plinths, a desk's pedestal): for them
the segmenter must not cut floor-standing solids out of the cluster as if they were a block the
object rests on."""

EXTENT_LOW, EXTENT_HIGH = 0.55, 1.5
TOP_LOW, TOP_HIGH = 0.85, 1.1


@dataclass(frozen=True)
class SizePrior:
    """Size prior [m]: highest point and horizontal extent of the object as a camera sees it.

    ``on_legs``: the object stands on thin legs, so a broad vertical face of the cluster that reaches
    the floor belongs to something else (the block under a tilted table's edge).
    """

    top_height: tuple[float, float]
    extent: tuple[float, float]
    on_legs: bool = True

    def admits(self, top: float, extent: float) -> bool:
        """Whether a cluster whose highest point is ``top`` and whose extent is ``extent`` fits."""
        return self.top_height[0] <= top <= self.top_height[1] and self.extent[0] <= extent <= self.extent[1]


def size_prior(spec: ObjectSpec, start: StartPose) -> SizePrior:
    """The prior of every object ``spec`` admits, resting at p_init as ``start`` says.

    Raises:
        ConfigError: the ranges admit an object that cannot be built (from the bounds' builders).
    """
    tops, widths, extents = [], [], []
    for bounds in (spec.smallest_bounds(), spec.largest_bounds()):
        for tilt_deg in (start.tilt_deg.low, start.tilt_deg.high):
            top, width, extent = resting_size(bounds, np.radians(tilt_deg))
            tops.append(top)
            widths.append(width)
            extents.append(extent)
    # a camera beside a tall object (a shelf, a cabinet) may see one side only: its narrower span
    return SizePrior(top_height=(TOP_LOW * min(tops), TOP_HIGH * max(tops)),
                     extent=(EXTENT_LOW * min(widths), EXTENT_HIGH * max(extents)),
                     on_legs=spec.category not in SOLID_BASE_CATEGORIES)


def resting_size(bounds: np.ndarray, tilt: float) -> tuple[float, float, float]:
    """Highest point, narrower and wider horizontal span [m] of the box ``bounds`` (2, 3) (object frame, on the
    floor) tipped by ``tilt`` [rad] about its −y foot line, as ``collabot.scene.sampling`` tips it
    (about +x: the +y side rises). The scene raises a tilt below the tipping angle to it; the
    margins of ``size_prior`` cover the few degrees that adds."""
    corners = np.array([[x, y, z] for x in bounds[:, 0] for y in bounds[:, 1] for z in bounds[:, 2]])
    pivot = np.array([0.0, bounds[0, 1], 0.0])
    turned = (corners - pivot) @ rotation_from_vector(np.array([tilt, 0.0, 0.0])).T
    spans = np.ptp(turned[:, :2], axis=0)
    return float(turned[:, 2].max()), float(spans.min()), float(spans.max())
