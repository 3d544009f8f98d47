"""Segmenters behind one interface: a mask of the named object in one RGB-D view.

- ``oracle``: the simulator's instance ids (an upper bound; every result row says when it ran).
- ``geometric``: no learned weights. Back-project the view, peel off the floor and walls by plane
  fitting, cluster the rest, and keep the cluster whose size fits the object's prior (derived from
  the task's object, ``collabot.perception.size_prior``), nearest the optical axis (the cameras are
  aimed at p_init).
- ``clipseg`` (``collabot.perception.open_vocab``): an open-vocabulary model from a local checkpoint.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import open3d as o3d
from scipy.spatial import cKDTree

from collabot.perception.camera import CameraView, back_project
from collabot.perception.planes import fit_plane
from collabot.perception.size_prior import SizePrior

Segmenter = Callable[[CameraView, str], np.ndarray]

WALL_MIN_WIDTH_M = 1.5  # a shelf or cabinet is at most 1.0 m wide; a room wall seen from a mast is wider


def oracle_segmenter(object_geoms: set[int]) -> Segmenter:
    """Mask = pixels whose simulator geom belongs to the object."""
    ids = np.array(sorted(object_geoms))

    def segment(view: CameraView, category: str) -> np.ndarray:
        return np.isin(view.geom_ids, ids)

    return segment


def geometric_segmenter(prior: SizePrior) -> Segmenter:
    """``geometric_segment`` with the task's object prior (``collabot.perception.size_prior``)."""

    def segment(view: CameraView, category: str) -> np.ndarray:
        return geometric_segment(view, prior)

    return segment


def geometric_segment(view: CameraView, prior: SizePrior, stride: int = 1) -> np.ndarray:
    """Plane removal + DBSCAN clustering + the object's size prior; uses depth only (no simulator ids)."""
    valid = view.depth > 0
    sparse = np.zeros_like(valid)
    sparse[::stride, ::stride] = True
    points = back_project(view.depth, valid & sparse, view.T_w_c, view.intrinsics)
    keep = _remove_structural_planes(points)
    rest = points[keep]
    if len(rest) == 0:
        return np.zeros_like(valid)
    rest = np.asarray(o3d.geometry.PointCloud(o3d.utility.Vector3dVector(rest)).voxel_down_sample(0.02).points)
    labels, best = _admitted_cluster(rest, prior, view)
    if best < 0:
        # robots crowding the object (six round one table) reach over its edge, and their arms join
        # it into one cluster taller and wider than the prior admits: nothing above the prior's
        # highest top can be the object, so cluster again without it
        rest = rest[rest[:, 2] <= prior.top_height[1]]
        labels, best = _admitted_cluster(rest, prior, view) if len(rest) else (labels, -1)
    if best < 0:
        return np.zeros_like(valid)
    # pieces of the same surface and parts hanging below it (a table's legs, seen apart from its
    # top) belong to the object
    main = rest[labels == best]
    low, high = main[:, :2].min(axis=0) - 0.02, main[:, :2].max(axis=0) + 0.02
    members = labels == best
    for label in range(labels.max() + 1):
        part = rest[labels == label]
        if label != best and np.all(part[:, :2] >= low) and np.all(part[:, :2] <= high) \
                and part[:, 2].max() < main[:, 2].max() + 0.02:
            members |= labels == label
    if prior.on_legs:
        members &= ~_floor_standing_solid(rest, members)
    chosen = cKDTree(rest[members])
    all_points = back_project(view.depth, valid, view.T_w_c, view.intrinsics)
    distance, _ = chosen.query(all_points, distance_upper_bound=0.03)
    mask = np.zeros_like(valid)
    v, u = np.nonzero(valid)
    mask[v[np.isfinite(distance)], u[np.isfinite(distance)]] = True
    return mask


def _admitted_cluster(rest: np.ndarray, prior: SizePrior, view: CameraView) -> tuple[np.ndarray, int]:
    """DBSCAN labels of the (M, 3) points and the label of the cluster the prior admits nearest the
    optical axis (-1: none). The cameras are aimed at the task's p_init, and a robot of the same
    size (a chair-sized arm on its base) stands aside."""
    # grazing views spread a surface's pixels far apart in depth: eps spans a few of them
    labels = np.asarray(o3d.geometry.PointCloud(o3d.utility.Vector3dVector(rest)).cluster_dbscan(eps=0.08,
                                                                                                  min_points=8))
    best, best_offset = -1, np.inf
    axis_origin, axis = view.T_w_c[:3, 3], view.T_w_c[:3, 2]
    for label in range(labels.max() + 1):
        member = rest[labels == label]
        if not prior.admits(float(member[:, 2].max()), float(np.ptp(member[:, :2], axis=0).max())):
            continue
        relative = member.mean(axis=0) - axis_origin
        offset = float(np.linalg.norm(relative - (relative @ axis) * axis))
        if offset < best_offset:
            best, best_offset = label, offset
    return labels, best


def _remove_structural_planes(points: np.ndarray, max_planes: int = 5) -> np.ndarray:
    """Boolean mask of points not on the floor or a wall (large horizontal / vertical planes)."""
    keep = np.ones(len(points), dtype=bool)
    for _ in range(max_planes):
        idx = np.flatnonzero(keep)
        if len(idx) < 100:
            break
        normal, d, inliers = fit_plane(points[idx], threshold=0.01)
        inlier_points = points[idx[inliers]]
        floor = abs(normal[2]) > 0.95 and abs(d / normal[2]) < 0.03
        wall = abs(normal[2]) < 0.1 and _is_wall(inlier_points)
        if not (floor or wall) or len(inliers) < 0.1 * len(idx):
            break
        keep[idx[inliers]] = False
    return keep


def _is_wall(plane_points: np.ndarray) -> bool:
    """Whether the points of a vertical plane hold a wall: one connected patch taller than 1 m and
    wider than furniture's broad faces (a shelf's side is 2 m by 0.36 m, a cabinet's front 1 m
    wide). The largest patch is judged, as a cabinet's front and a robot's side may share a plane."""
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(plane_points)).voxel_down_sample(0.03)
    patches = np.asarray(cloud.cluster_dbscan(eps=0.08, min_points=3))
    if patches.max() < 0:
        return False
    patch = np.asarray(cloud.points)[patches == np.bincount(patches[patches >= 0]).argmax()]
    spread = np.ptp(patch, axis=0)
    return bool(spread[2] > 1.0 and np.hypot(spread[0], spread[1]) > WALL_MIN_WIDTH_M)


def _floor_standing_faces(points: np.ndarray, members: np.ndarray, max_planes: int = 8,
                          min_width: float = 0.12) -> np.ndarray:
    """Points of ``members`` on broad, solid vertical planes that reach the floor: a block or box the
    object rests on or touches, not a leg (narrower than ``min_width`` [m]) nor a chair's side frame
    (legs and a stretcher in one plane, mostly empty between them).

    The cluster's planes are peeled off largest first (the object's own top and faces among them);
    only those that stand on the floor, are vertical, broad and tall are reported.
    """
    found = np.zeros(len(points), dtype=bool)
    peeled = ~members
    for _ in range(max_planes):
        idx = np.flatnonzero(~peeled)
        if len(idx) < 30:
            break
        normal, _, inliers = fit_plane(points[idx], threshold=0.015)
        if len(inliers) < 15:
            break
        peeled[idx[inliers]] = True
        # the plane may cut through other parts (legs in line with a block's face): keep its largest patch
        patch_cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points[idx[inliers]]))
        patches = np.asarray(patch_cloud.cluster_dbscan(eps=0.05, min_points=3))
        if patches.max() < 0:
            continue
        inliers = inliers[patches == np.bincount(patches[patches >= 0]).argmax()]
        face = points[idx[inliers]]
        along = np.cross(normal, [0.0, 0.0, 1.0])
        width = float(np.ptp(face @ along)) if np.linalg.norm(along) > 1e-6 else 0.0
        if abs(normal[2]) < 0.15 and face[:, 2].min() < 0.05 and width > min_width and np.ptp(face[:, 2]) > 0.15 \
                and _filled_fraction(np.stack([face @ along, face[:, 2]], axis=1)) > 0.75:
            found[idx[inliers]] = True
    return found


def _filled_fraction(uv: np.ndarray, cell: float = 0.03) -> float:
    """Share of the (N, 2) in-plane points' bounding box covered by ``cell``-sized squares holding a
    point: near 1 for a solid face, low for a frame of legs and rails that happen to be coplanar."""
    cells = np.floor((uv - uv.min(axis=0)) / cell).astype(np.int64)
    shape = cells.max(axis=0) + 1
    return len(np.unique(cells, axis=0)) / float(shape[0] * shape[1])


def _floor_standing_solid(points: np.ndarray, members: np.ndarray) -> np.ndarray:
    """Points of ``members`` inside the box spanned by the floor-standing faces (the block's top and
    hidden corners with them), up to 1 cm above the faces' top: what the object rests on."""
    faces = _floor_standing_faces(points, members)
    if not faces.any():
        return faces
    low = points[faces].min(axis=0) - 0.015
    high = points[faces].max(axis=0) + np.array([0.015, 0.015, 0.01])
    return members & np.all((points >= low) & (points <= high), axis=1)


def mask_iou(a: np.ndarray, b: np.ndarray) -> float:
    """Intersection over union of two boolean masks (1 when both are empty)."""
    union = np.logical_or(a, b).sum()
    return 1.0 if union == 0 else float(np.logical_and(a, b).sum() / union)
