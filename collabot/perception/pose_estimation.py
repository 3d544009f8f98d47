"""Camera poses estimated from the RGB-D images themselves: the ``colmap`` camera-pose mode.

Real captures come without the simulator's camera poses, so this module recovers them.

World frame: the pose of one *anchor* view is given (a robot knows where it stands in the room:
in the pipeline robot 0's camera); every other pose is estimated relative to it and is therefore
metric and in the world frame. No other pose is read: ``CameraView.T_w_c`` of the views is
ignored, so the estimate cannot fall back on ground truth.

Method, per view pair (a registered, b not yet):

1. SIFT features, ratio-tested and cross-checked matches (pycolmap, CPU).
2. Metric 3D points: a's matched keypoints back-projected with a's depth (inverse depth
   interpolated at the sub-pixel keypoint, exact on planes; keypoints on depth edges dropped).
   PnP of b's keypoints against them (pycolmap LO-RANSAC + refinement) gives b's pose in the
   world directly, scale included: no scale or frame alignment step is needed.
3. Several PnP hypotheses, each on the previous ones' outliers: on a checkered floor a
   lattice-shifted pose gathers as many inliers as the true one.
4. Dense depth check: each view's depth points, projected into the other view, must not lie in
   front of the surface that view sees (its free space). The most consistent hypothesis is
   refined by point-to-plane ICP of b's depth onto a's, and accepted only if ICP moved it little
   and it is still consistent; else the next pair is tried. A view no pair registers is reported
   unregistered.

Views are registered greedily from the anchor, the pair with the most feature matches first.

Limits found on the TABLE-2 room (``benchmarks/pose_estimation.py``): two robot cameras 30-180
deg apart round the table share no correct feature match (one repeated checker on the floor,
uniform walls and table top), so their views alone stay unregistered; a sweep of frames between
the robots (``collabot.perception.extra_views``) links them. The room is also nearly symmetric
under quarter and half turns about the table, so a wide-baseline pair can register at a turned
pose that every image and depth check accepts; only the capture can rule that out, by naming
the pairs that are neighbours and how far apart they can be turned (``max_pair_rotation_deg``).
COLMAP's incremental mapping on an orbit of the room folds in the same way (views half a turn
apart reconstructed at one place), which is why the poses are chained pair by pair instead.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from itertools import combinations

import numpy as np
import open3d as o3d
import pycolmap

from collabot.errors import StageFailure
from collabot.perception.camera import CameraIntrinsics, CameraView, back_project, project


@dataclass(frozen=True)
class PoseEstimationOptions:
    """Thresholds of the registration (defaults measured on the TABLE-2 room, noise-free depth,
    320 × 240 and 640 × 480: correct pairs scored at least 0.988, wrong ones at most 0.944).

    Attributes:
        min_matches: feature matches a pair needs before PnP is tried.
        max_hypotheses: PnP hypotheses per pair (each on the previous ones' outliers).
        min_inliers: PnP inliers a hypothesis needs.
        min_initial_consistency: depth agreement the best PnP hypothesis needs before ICP.
        min_consistency: depth agreement the ICP-refined pose needs to be accepted.
        min_overlap: fraction of one view's depth points that must fall inside the other's image.
        max_correction_m, max_correction_deg: how far ICP may move the PnP pose; further means it
            slid into another symmetric fit of the room instead of refining.
        agree_m, agree_fraction: two depths agree within the larger of ``agree_m`` and
            ``agree_fraction`` of the depth; raise them to about three times the sensor's noise.
        voxel_m: voxel of the depth clouds for ICP.
        icp_distance_m: ICP correspondence distance (the PnP pose is within a few cm).
        max_pair_rotation_deg: prior of the capture: how far apart in orientation two paired views
            may be (neighbouring frames of a sweep are a few steps apart); 180 disables it. Views
            a half or quarter turn apart in a room with that symmetry look alike to every check.
        seed: RANSAC seed, so a run is reproducible.
    """

    min_matches: int = 20
    max_hypotheses: int = 4
    min_inliers: int = 8
    min_initial_consistency: float = 0.5
    min_consistency: float = 0.98
    min_overlap: float = 0.2
    max_correction_m: float = 0.2
    max_correction_deg: float = 5.0
    agree_m: float = 0.03
    agree_fraction: float = 0.02
    voxel_m: float = 0.02
    icp_distance_m: float = 0.05
    max_pair_rotation_deg: float = 180.0
    seed: int = 0


@dataclass(frozen=True)
class PoseEstimate:
    """Estimated camera poses, by view id.

    Attributes:
        T_w_c: (4, 4) camera-to-world pose (OpenCV axes) of every registered view.
        reference: the view each registered view was registered from (the anchor: itself).
        consistency: dense depth agreement with that reference view (1 for the anchor).
        unregistered: ids of the views no pair could register.
        timings: wall times [s] of ``extract``, ``match``, ``pnp`` and ``verify_refine``.
    """

    T_w_c: dict[int, np.ndarray]
    reference: dict[int, int]
    consistency: dict[int, float]
    unregistered: tuple[int, ...]
    timings: dict[str, float]


@dataclass(frozen=True)
class _Features:
    keypoints: pycolmap.FeatureKeypoints
    descriptors: pycolmap.FeatureDescriptors
    xy: np.ndarray  # (N, 2) COLMAP pixel coordinates (pixel centres at +0.5)


def estimate_camera_poses(views: Sequence[CameraView], anchor_pose: np.ndarray, anchor: int = 0,
                          pairs: Sequence[tuple[int, int]] | None = None,
                          options: PoseEstimationOptions | None = None) -> PoseEstimate:
    """Poses of all ``views`` in the world, given only ``anchor_pose``: T_w_c of view id ``anchor``.

    ``pairs`` (view ids) are the views that may be matched, e.g. neighbours in capture order;
    all pairs by default. In a room symmetric under a rotation, a wide-baseline pair can register
    at the symmetric pose and pass every check, so captures of such rooms name their pairs.
    Nothing is taken from ``view.T_w_c``.

    Raises:
        ValueError: view ids repeat, or ``anchor`` or a pair names a view that is not given.
    """
    options = options or PoseEstimationOptions()
    index = {view.view_id: i for i, view in enumerate(views)}
    if len(index) != len(views):
        raise ValueError("view ids must be unique")
    pairs = list(combinations(index, 2)) if pairs is None else list(pairs)
    unknown = {anchor, *(v for pair in pairs for v in pair)} - set(index)
    if unknown:
        raise ValueError(f"view id(s) {sorted(unknown)} not among the views")
    timings = {"extract": 0.0, "match": 0.0, "pnp": 0.0, "verify_refine": 0.0}
    started = time.perf_counter()
    extractor = pycolmap.FeatureExtractor.create(pycolmap.FeatureExtractionOptions())
    features = {view.view_id: _extract(extractor, view) for view in views}
    timings["extract"] = time.perf_counter() - started

    started = time.perf_counter()
    matcher = pycolmap.FeatureMatcher.create(pycolmap.FeatureMatchingOptions())
    matches: dict[tuple[int, int], np.ndarray] = {}
    for a, b in pairs:
        m = np.asarray(matcher.match(features[a].keypoints, features[a].descriptors, features[b].keypoints,
                                     features[b].descriptors), dtype=np.int64).reshape(-1, 2)
        matches[a, b], matches[b, a] = m, m[:, ::-1]
    timings["match"] = time.perf_counter() - started

    started = time.perf_counter()
    clouds = {view.view_id: _CameraCloud(view, options.voxel_m) for view in views}
    timings["verify_refine"] += time.perf_counter() - started
    poses = {anchor: np.asarray(anchor_pose, dtype=float)}
    reference, consistency = {anchor: anchor}, {anchor: 1.0}
    tried: set[tuple[int, int]] = set()
    while True:
        candidates = [(len(m), a, b) for (a, b), m in matches.items()
                      if a in poses and b not in poses and (a, b) not in tried and len(m) >= options.min_matches]
        if not candidates:
            break
        _, a, b = max(candidates)
        tried.add((a, b))
        result = _register(views[index[a]], poses[a], features[a], clouds[a], views[index[b]], features[b],
                           clouds[b], matches[a, b], options, timings)
        if result is not None:
            poses[b], consistency[b] = result
            reference[b] = a
    unregistered = tuple(view.view_id for view in views if view.view_id not in poses)
    return PoseEstimate(poses, reference, consistency, unregistered, timings)


def pose_errors(estimated: Sequence[np.ndarray], truth: Sequence[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Position errors [m] and rotation errors [deg] of (4, 4) poses against the true ones."""
    positions, angles = [], []
    for T, T_true in zip(estimated, truth, strict=True):
        positions.append(float(np.linalg.norm(T[:3, 3] - T_true[:3, 3])))
        angles.append(_angle_deg(T[:3, :3].T @ T_true[:3, :3]))
    return np.array(positions), np.array(angles)


def apply_estimated_poses(views: Sequence[CameraView], estimate: PoseEstimate,
                          require_all: bool = True) -> list[CameraView]:
    """Copies of the views carrying their estimated poses, ready for ``fuse_views``.

    Raises:
        StageFailure: (``perception``) some view is not registered and ``require_all`` is set;
            without it the unregistered views are left out.
    """
    missing = [view.view_id for view in views if view.view_id not in estimate.T_w_c]
    if missing and require_all:
        raise StageFailure("perception", f"camera pose not recovered for view(s) {missing}: no consistent "
                           "feature registration with a registered view")
    return [replace(view, T_w_c=estimate.T_w_c[view.view_id]) for view in views if view.view_id in estimate.T_w_c]


def _extract(extractor: pycolmap.FeatureExtractor, view: CameraView) -> _Features:
    grey = np.ascontiguousarray(np.round(view.rgb.astype(float) @ [0.299, 0.587, 0.114]).astype(np.uint8))
    keypoints, descriptors = extractor.extract_from_uint8_array(grey)
    xy = pycolmap.keypoints_to_matrix(keypoints)[:, :2].astype(float).reshape(-1, 2)
    return _Features(keypoints, descriptors, xy)


def _colmap_camera(K: CameraIntrinsics) -> pycolmap.Camera:
    """COLMAP puts pixel centres at +0.5, the project at integers: the principal point shifts."""
    camera = pycolmap.Camera()
    camera.model = pycolmap.CameraModelId.PINHOLE
    camera.width, camera.height = K.width, K.height
    camera.params = [K.fx, K.fy, K.cx + 0.5, K.cy + 0.5]
    return camera


def _points_at(view: CameraView, xy: np.ndarray, max_step: float = 0.05) -> tuple[np.ndarray, np.ndarray]:
    """Camera-frame points (M, 3) at COLMAP keypoints and which are valid (no depth edge, depth seen).

    Inverse depth is bilinear in the image on a plane, so it is interpolated rather than depth.
    """
    K = view.intrinsics
    uv = xy - 0.5
    u0 = np.clip(np.floor(uv[:, 0]).astype(int), 0, K.width - 2)
    v0 = np.clip(np.floor(uv[:, 1]).astype(int), 0, K.height - 2)
    fu, fv = np.clip(uv[:, 0] - u0, 0, 1), np.clip(uv[:, 1] - v0, 0, 1)
    depth = view.depth.astype(float)
    corners = np.stack([depth[v0, u0], depth[v0, u0 + 1], depth[v0 + 1, u0], depth[v0 + 1, u0 + 1]])
    valid = (corners.min(axis=0) > 0) & (corners.max(axis=0) < (1 + max_step) * corners.min(axis=0))
    weights = np.stack([(1 - fu) * (1 - fv), fu * (1 - fv), (1 - fu) * fv, fu * fv])
    z = 1.0 / np.sum(weights / np.where(corners > 0, corners, 1.0), axis=0)
    return np.column_stack([(uv[:, 0] - K.cx) * z / K.fx, (uv[:, 1] - K.cy) * z / K.fy, z]), valid


class _CameraCloud:
    """A view's depth as camera-frame points: sparse samples for the free-space check, a voxel
    cloud with normals for ICP (built once per view, reused by every pair it is in)."""

    def __init__(self, view: CameraView, voxel: float, stride: int = 4) -> None:
        sample = np.zeros(view.depth.shape, dtype=bool)
        sample[::stride, ::stride] = True
        self.samples = back_project(view.depth, sample, np.eye(4), view.intrinsics)
        dense = np.zeros(view.depth.shape, dtype=bool)
        dense[::2, ::2] = True
        self.cloud = o3d.geometry.PointCloud(
            o3d.utility.Vector3dVector(back_project(view.depth, dense, np.eye(4), view.intrinsics)),
        ).voxel_down_sample(voxel)
        self.cloud.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=4 * voxel, max_nn=30))


def _register(view_a: CameraView, T_a: np.ndarray, features_a: _Features, cloud_a: _CameraCloud,
              view_b: CameraView, features_b: _Features, cloud_b: _CameraCloud, matches: np.ndarray,
              options: PoseEstimationOptions, timings: dict[str, float]) -> tuple[np.ndarray, float] | None:
    """b's world pose and its depth consistency from a's known pose, or None if not verified."""
    started = time.perf_counter()
    local, valid = _points_at(view_a, features_a.xy[matches[:, 0]])
    points_w = (local @ T_a[:3, :3].T + T_a[:3, 3])[valid]
    pixels_b = features_b.xy[matches[valid, 1]]
    hypotheses = [T_b for T_b in _pnp_hypotheses(pixels_b, points_w, _colmap_camera(view_b.intrinsics), options)
                  if _angle_deg(T_a[:3, :3].T @ T_b[:3, :3]) <= options.max_pair_rotation_deg]
    timings["pnp"] += time.perf_counter() - started
    started = time.perf_counter()
    try:
        scored = [(_consistency(view_a, T_a, cloud_a, view_b, T_b, cloud_b, options), T_b) for T_b in hypotheses]
        scored = [(score, T_b) for score, T_b in scored if score is not None]
        if not scored:
            return None
        score, T_pnp = max(scored, key=lambda item: item[0])
        if score < options.min_initial_consistency:
            return None
        T_b = _icp(cloud_a, T_a, cloud_b, T_pnp, options)
        correction = np.linalg.inv(T_pnp) @ T_b
        if np.linalg.norm(correction[:3, 3]) > options.max_correction_m \
                or _angle_deg(correction[:3, :3]) > options.max_correction_deg:
            return None
        score = _consistency(view_a, T_a, cloud_a, view_b, T_b, cloud_b, options)
        return (T_b, score) if score is not None and score >= options.min_consistency else None
    finally:
        timings["verify_refine"] += time.perf_counter() - started


def _pnp_hypotheses(pixels: np.ndarray, points_w: np.ndarray, camera: pycolmap.Camera,
                    options: PoseEstimationOptions) -> list[np.ndarray]:
    """World poses T_w_c from successive LO-RANSAC PnP runs, each on the previous runs' outliers."""
    estimation = pycolmap.AbsolutePoseEstimationOptions()
    estimation.ransac.random_seed = options.seed
    hypotheses = []
    for _ in range(options.max_hypotheses):
        if len(points_w) < options.min_inliers:
            break
        result = pycolmap.estimate_and_refine_absolute_pose(pixels, points_w, camera, estimation)
        if result is None or result["num_inliers"] < options.min_inliers:
            break
        hypotheses.append(np.linalg.inv(np.vstack([result["cam_from_world"].matrix(), [0, 0, 0, 1]])))
        outliers = ~np.asarray(result["inlier_mask"], dtype=bool)
        pixels, points_w = pixels[outliers], points_w[outliers]
    return hypotheses


def _consistency(view_a: CameraView, T_a: np.ndarray, cloud_a: _CameraCloud, view_b: CameraView,
                 T_b: np.ndarray, cloud_b: _CameraCloud, options: PoseEstimationOptions) -> float | None:
    """Fraction of depth points of each view that agree with the other view's depth, the worse of
    the two directions; None when the views overlap too little to tell.

    A point that lands behind the surface the other camera sees is occluded there and says
    nothing; one that lands in front of it contradicts that camera's free space.
    """
    scores = []
    for samples, T_from, view_to, T_to in ((cloud_b.samples, T_b, view_a, T_a), (cloud_a.samples, T_a, view_b, T_b)):
        points_w = samples @ T_from[:3, :3].T + T_from[:3, 3]
        uv, z = project(points_w, T_to, view_to.intrinsics)
        K = view_to.intrinsics
        pixel = np.round(uv).astype(int)
        inside = (z > 0) & (pixel[:, 0] >= 0) & (pixel[:, 0] < K.width) & (pixel[:, 1] >= 0) \
            & (pixel[:, 1] < K.height)
        if inside.sum() < options.min_overlap * len(samples):
            return None
        seen = view_to.depth[pixel[inside, 1], pixel[inside, 0]].astype(float)
        z = z[inside][seen > 0]
        seen = seen[seen > 0]
        tolerance = np.maximum(options.agree_m, options.agree_fraction * seen)
        agree = np.abs(z - seen) < tolerance
        contradict = z < seen - tolerance
        decided = agree.sum() + contradict.sum()
        if decided == 0:
            return None
        scores.append(agree.sum() / decided)
    return float(min(scores))


def _icp(cloud_a: _CameraCloud, T_a: np.ndarray, cloud_b: _CameraCloud, T_b: np.ndarray,
         options: PoseEstimationOptions) -> np.ndarray:
    """b's pose refined by point-to-plane ICP of its depth cloud onto a's (in a's world frame)."""
    target = o3d.geometry.PointCloud(cloud_a.cloud).transform(T_a)
    registration = o3d.pipelines.registration
    result = registration.registration_icp(
        cloud_b.cloud, target, options.icp_distance_m, T_b, registration.TransformationEstimationPointToPlane(),
        registration.ICPConvergenceCriteria(max_iteration=50))
    return np.asarray(result.transformation)


def _angle_deg(R: np.ndarray) -> float:
    """Rotation angle [deg] of a rotation matrix."""
    return float(np.degrees(np.arccos(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0))))
