"""Where the cameras saw through: space observed free of the object, for judging a pinch's fingers.

A point cloud says where surfaces are, not where they are not: a finger placed in a gap of the
cloud (a row of voxels a grazing view missed on a desk's top, the inside of a panel whose far face
is unseen) collides with nothing in it, yet with the object. A point is seen free when some camera
looks at it and the first surface of the object along that ray lies beyond it: each view's depth
buffer is rebuilt from the fused cloud (every point projected, the nearest kept, splatted over
2 × 2 cells of a half-resolution image, so that 1 cm voxels leave no gaps), and a point counts as
free in a view when the buffer there is farther by at least ``FREE_MARGIN_M``, or empty with no
object cell within ``CLEAR_CELLS`` (the ray missed the object, rather than a gap in its image).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from collabot.perception.camera import CameraIntrinsics, project

FREE_MARGIN_M = 0.015  # a surface this far beyond a point along the ray leaves the point free
DOWNSAMPLE = 2  # image pixels per depth-buffer cell along each axis
MIN_DEPTH_M = 0.05
CLEAR_CELLS = 2  # an empty cell counts as a missed ray only with no object cell this near


@dataclass(frozen=True)
class ViewDepth:
    """One camera's depth buffer of the object (inf where its rays missed it)."""

    T_w_c: np.ndarray
    intrinsics: CameraIntrinsics
    depth: np.ndarray  # (rows, cols) z-depth [m] at half resolution
    clear: np.ndarray  # (rows, cols) no object within CLEAR_CELLS: the ray surely missed it


class SeenFreeSpace:
    """The object's cloud as each camera saw it; ``free`` asks which points some camera saw through."""

    def __init__(self, points: np.ndarray, cameras: Sequence[tuple[np.ndarray, CameraIntrinsics]]) -> None:
        self.views = []
        for T, K in cameras:
            depth = _depth_buffer(points, T, K)
            self.views.append(ViewDepth(T, K, depth, _clear(depth)))

    def free(self, samples: np.ndarray) -> np.ndarray:
        """(M,) whether each (M, 3) point (the cloud's frame) was seen free by at least one camera."""
        seen = np.zeros(len(samples), dtype=bool)
        for view in self.views:
            cells, z = _cells(samples, view.T_w_c, view.intrinsics)
            rows, cols = view.depth.shape
            inside = (z > MIN_DEPTH_M) & (cells[:, 0] >= 0) & (cells[:, 0] < rows) & \
                     (cells[:, 1] >= 0) & (cells[:, 1] < cols)
            surface = np.full(len(samples), -np.inf)
            surface[inside] = view.depth[cells[inside, 0], cells[inside, 1]]
            missed = np.zeros(len(samples), dtype=bool)
            missed[inside] = view.clear[cells[inside, 0], cells[inside, 1]]
            finite = np.isfinite(surface)
            seen |= inside & ((finite & (surface > z + FREE_MARGIN_M)) | (~finite & missed))
        return seen


def _cells(points: np.ndarray, T_w_c: np.ndarray, K: CameraIntrinsics) -> tuple[np.ndarray, np.ndarray]:
    """(M, 2) integer (row, column) depth-buffer cells and (M,) depths of points seen by a camera."""
    uv, z = project(points, T_w_c, K)
    with np.errstate(invalid="ignore"):
        cells = np.floor(uv[:, ::-1] / DOWNSAMPLE)
    return np.nan_to_num(cells, nan=-1.0, posinf=-1.0, neginf=-1.0).astype(np.int64), z


def _clear(depth: np.ndarray) -> np.ndarray:
    """Cells whose whole neighbourhood is empty: a gap in the cloud's image is not a missed ray."""
    occupied = np.isfinite(depth)
    grown = occupied.copy()
    rows, cols = depth.shape
    for dr in range(-CLEAR_CELLS, CLEAR_CELLS + 1):
        for dc in range(-CLEAR_CELLS, CLEAR_CELLS + 1):
            src = occupied[max(dr, 0):rows + min(dr, 0), max(dc, 0):cols + min(dc, 0)]
            grown[max(-dr, 0):rows + min(-dr, 0), max(-dc, 0):cols + min(-dc, 0)] |= src
    return ~grown


def _depth_buffer(points: np.ndarray, T_w_c: np.ndarray, K: CameraIntrinsics) -> np.ndarray:
    rows, cols = -(-K.height // DOWNSAMPLE), -(-K.width // DOWNSAMPLE)
    depth = np.full((rows, cols), np.inf)
    cells, z = _cells(points, T_w_c, K)
    for dr in (0, 1):  # a voxel covers about a cell and a half at the cameras' range: splat it on 2 × 2
        for dc in (0, 1):
            r, c = cells[:, 0] + dr, cells[:, 1] + dc
            ok = (z > MIN_DEPTH_M) & (r >= 0) & (r < rows) & (c >= 0) & (c < cols)
            np.minimum.at(depth, (r[ok], c[ok]), z[ok])
    return depth
