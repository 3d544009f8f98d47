"""Convex floor polygons and their overlap test, for checking a level-carried object on the floor.

A level object's collision footprint is a convex polygon turned only about z, and the room's
obstacles are boxes standing on the floor, so overlap in 3D reduces to overlap of their floor
projections: the separating-axis test for two convex polygons decides it exactly.
"""

from __future__ import annotations

import numpy as np


def convex_hull(points: np.ndarray) -> np.ndarray:
    """(M, 2) counter-clockwise hull of (P, 2) points (monotone chain, collinear points dropped)."""
    unique = np.unique(np.asarray(points, dtype=float), axis=0)  # sorted by x, then y
    if len(unique) < 3:
        return unique

    def half(ordered: np.ndarray) -> list[np.ndarray]:
        chain: list[np.ndarray] = []
        for p in ordered:
            while len(chain) >= 2 and _turn(chain[-2], chain[-1], p) <= 0.0:
                chain.pop()
            chain.append(p)
        return chain

    lower, upper = half(unique), half(unique[::-1])
    return np.array(lower[:-1] + upper[:-1])


def _turn(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """z of (a - o) x (b - o): positive for a left turn o -> a -> b."""
    return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))


def outline(parts) -> np.ndarray:
    """(M, 2) convex hull of the parts' object-frame bounding boxes projected on the floor.

    The same boxes ``approach.object_footprint`` uses, so a cylinder or a rotated board is
    covered by its bounding box; the hull also closes the gaps between legs, which no robot
    could use while carrying.
    """
    corners = []
    for part in parts:
        lo, hi = part.aabb
        corners += [[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]]
    return convex_hull(np.array(corners))


def inflate(polygon: np.ndarray, margin: float, sides: int = 16) -> np.ndarray:
    """(M, 2) convex polygon containing every point within ``margin`` [m] of convex ``polygon``.

    The disc is replaced by the regular ``sides``-gon circumscribed about it, so the result
    over-covers the exact rounded offset by at most ``margin * (1 / cos(pi / sides) - 1)``.
    """
    if margin <= 0.0:
        return polygon
    angles = 2.0 * np.pi * np.arange(sides) / sides
    disc = margin / np.cos(np.pi / sides) * np.column_stack([np.cos(angles), np.sin(angles)])
    return convex_hull((polygon[:, None, :] + disc[None, :, :]).reshape(-1, 2))


def rectangle(cx: float, cy: float, hx: float, hy: float, yaw: float = 0.0) -> np.ndarray:
    """(4, 2) counter-clockwise corners of a rectangle with centre, half sizes [m] and yaw [rad]."""
    local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
    return place(local, cx, cy, yaw)


def place(polygon: np.ndarray, x: float, y: float, yaw: float) -> np.ndarray:
    """(M, 2) ``polygon`` turned by ``yaw`` [rad] about the origin and moved to (x, y) [m]."""
    c, s = np.cos(yaw), np.sin(yaw)
    return polygon @ np.array([[c, s], [-s, c]]) + (x, y)


def edge_normals(polygon: np.ndarray) -> np.ndarray:
    """(M, 2) outward (not normalised) normals of a counter-clockwise polygon's edges."""
    edges = np.roll(polygon, -1, axis=0) - polygon
    return np.column_stack([edges[:, 1], -edges[:, 0]])


def overlap(a: np.ndarray, b: np.ndarray, axes: np.ndarray | None = None) -> bool:
    """Whether convex polygons ``a`` and ``b`` (counter-clockwise) share interior area.

    Args:
        axes: (K, 2) candidate separating axes; both polygons' edge normals when None (pass
            them precomputed when one polygon is tested many times).
    """
    if axes is None:
        axes = np.vstack([edge_normals(a), edge_normals(b)])
    pa, pb = a @ axes.T, b @ axes.T
    separated = (pa.max(axis=0) <= pb.min(axis=0)) | (pb.max(axis=0) <= pa.min(axis=0))
    return not bool(separated.any())
