"""Camera poses estimated from the RGB-D images themselves: the ``colmap`` camera-pose mode.

Real captures come without the simulator's camera poses, so this module recovers them.

World frame: the pose of one *anchor* view is given (a robot knows where it stands in the room:
in the pipeline robot 0's camera); every other view's pose is estimated relative to it and is
therefore metric and in the world frame. No other pose is ever read: ``CameraView.T_w_c`` of the
views is ignored, so the estimate cannot fall back on ground truth.

Method, per view pair (a registered, b unregistered):

1. SIFT features and mutual-nearest-neighbour matches (pycolmap, CPU).
2. Metric 3D points: a's matched keypoints back-projected with a's depth (inverse depth
   interpolated at the sub-pixel keypoint, which is exact on planes; keypoints on depth edges are
   dropped). PnP of b's keypoints against them (pycolmap LO-RANSAC + refinement) gives b's pose in
   the world directly, metric scale included.
3. Several PnP hypotheses (re-run on the outliers of the previous ones): repetitive texture such as
   a checkered floor makes a wrong, lattice-shifted pose a consensus as large as the true one.
4. Dense depth check of each hypothesis: b's depth points projected into a must not lie in
   front of the surface a sees (free space), and vice versa; the hypothesis with the largest
   consistent fraction wins, and is refined by point-to-plane ICP of b's depth onto a's.
5. Accepted only if the refined pose is still consistent and the two views overlap; otherwise the
   next pair is tried, and a view no pair registers is flagged unregistered.

Views are registered greedily from the anchor, the pair with the most feature matches first.

Why the extra views: in the TABLE-2 room two robot cameras 30-180 deg apart around the table
share no correct feature match (the floor is one repeated checker, walls and table top are
uniform, and the room is nearly symmetric under a half turn about the table). A short sweep of
frames between the robots' places (``collabot.perception.extra_views``) links them in steps
small enough to match.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np
import open3d as o3d
import pycolmap

from collabot.errors import StageFailure
from collabot.perception.camera import CameraIntrinsics, CameraView, back_project, project


@dataclass(frozen=True)
class PoseEstimationOptions:
    """Thresholds of the registration (defaults measured on the TABLE-2 room, 640 × 480).

    Attributes:
        min_matches: feature matches a pair needs before PnP is tried.
        max_hypotheses: PnP hypotheses per pair (each on the previous ones' outliers).
        min_inliers: PnP inliers a hypothesis needs.
        min_consistency: fraction of depth points that must agree (not lie in free space) after ICP.
        min_overlap: fraction of one view's depth points that must fall inside the other's image.
        voxel_m: voxel of the depth clouds for ICP.
        icp_distance_m: ICP correspondence distance (the PnP pose is within a few cm).
        seed: RANSAC seed, so a run is reproducible.
    """

    min_matches: int = 20
    max_hypotheses: int = 4
    min_inliers: int = 8
    min_consistency: float = 0.9
    min_overlap: float = 0.2
    voxel_m: float = 0.02
    icp_distance_m: float = 0.05
    seed: int = 0


@dataclass(frozen=True)
class PoseEstimate:
    """Estimated camera poses of the input views, in their order.

    Attributes:
        T_w_c: (4, 4) camera-to-world pose (OpenCV axes) per view; None where not registered.
        reference: index of the view each one was registered from (the anchor: itself).
        consistency: dense depth agreement with the reference view (1 for the anchor, 0 if none).
        timings: wall times [s] of ``extract``, ``match``, ``pnp`` and ``verify_refine``.
    """

    T_w_c: tuple[np.ndarray | None, ...]
    reference: tuple[int | None, ...]
    consistency: tuple[float, ...]
    timings: dict[str, float] = field(default_factory=dict)

    @property
    def registered(self) -> tuple[bool, ...]:
        return tuple(T is not None for T in self.T_w_c)


@dataclass(frozen=True)
class _Features:
    keypoints: pycolmap.FeatureKeypoints
    descriptors: pycolmap.FeatureDescriptors
    xy: np.ndarray  # (N, 2) COLMAP pixel coordinates (pixel centres at +0.5)


def estimate_camera_poses(views: Sequence[CameraView], anchor_pose: np.ndarray, anchor: int = 0,
                          options: PoseEstimationOptions | None = None) -> PoseEstimate:
    """Poses of all ``views`` in the world, given only ``anchor_pose`` (T_w_c of ``views[anchor]``).

    Views that cannot be registered get ``None``; nothing is taken from ``view.T_w_c``.
    """
    options = options or PoseEstimationOptions()
    timings = {"extract": 0.0, "match": 0.0, "pnp": 0.0, "verify_refine": 0.0}
    started = time.perf_counter()
    extractor = pycolmap.FeatureExtractor.create(pycolmap.FeatureExtractionOptions())
    features = [_extract(extractor, view) for view in views]
    timings["extract"] = time.perf_counter() - started

    started = time.perf_counter()
    matcher = pycolmap.FeatureMatcher.create(pycolmap.FeatureMatchingOptions())
    matches: dict[tuple[int, int], np.ndarray] = {}
    for a in range(len(views)):
        for b in range(a + 1, len(views)):
            m = np.asarray(matcher.match(features[a].keypoints, features[a].descriptors, features[b].keypoints,
                                         features[b].descriptors), dtype=np.int64).reshape(-1, 2)
            matches[a, b], matches[b, a] = m, m[:, ::-1]
    timings["match"] = time.perf_counter() - started

    poses: dict[int, np.ndarray] = {anchor: np.asarray(anchor_pose, dtype=float)}
    reference: dict[int, int] = {anchor: anchor}
    consistency: dict[int, float] = {anchor: 1.0}
    started = time.perf_counter()
    clouds = [_CameraCloud(view, options.voxel_m) for view in views]
    timings["verify_refine"] += time.perf_counter() - started
    tried: set[tuple[int, int]] = set()
    while True:
        pairs = [(len(matches[a, b]), a, b) for a in poses for b in range(len(views))
                 if b not in poses and (a, b) not in tried and len(matches[a, b]) >= options.min_matches]
        if not pairs:
            break
        _, a, b = max(pairs)
        tried.add((a, b))
        result = _register(views[a], poses[a], features[a], clouds[a], views[b], features[b], clouds[b],
                           matches[a, b], options, timings)
        if result is not None:
            poses[b], consistency[b] = result
            reference[b] = a
    return PoseEstimate(tuple(poses.get(i) for i in range(len(views))),
                        tuple(reference.get(i) for i in range(len(views))),
                        tuple(consistency.get(i, 0.0) for i in range(len(views))), timings)


def pose_errors(estimated: Sequence[np.ndarray], truth: Sequence[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Position errors [m] and rotation errors [deg] of (4, 4) poses against the true ones."""
    positions, angles = [], []
    for T, T_true in zip(estimated, truth, strict=True):
        positions.append(float(np.linalg.norm(T[:3, 3] - T_true[:3, 3])))
        cos = (np.trace(T[:3, :3].T @ T_true[:3, :3]) - 1.0) / 2.0
        angles.append(float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))))
    return np.array(positions), np.array(angles)


def apply_estimated_poses(views: Sequence[CameraView], estimate: PoseEstimate,
                          require_all: bool = True) -> list[CameraView]:
    """Copies of the views carrying the estimated poses, ready for ``fuse_views``.

    Raises:
        StageFailure: (``perception``) some view is not registered and ``require_all`` is set;
            without it the unregistered views are left out.
    """
    missing = [view.view_id for view, T in zip(views, estimate.T_w_c, strict=True) if T is None]
    if missing and require_all:
        raise StageFailure("perception", f"camera pose not recovered for view(s) {missing}: "
                           "too few consistent feature matches with any registered view")
    return [replace(view, T_w_c=T) for view, T in zip(views, estimate.T_w_c, strict=True) if T is not None]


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
    hypotheses = _pnp_hypotheses(pixels_b, points_w, _colmap_camera(view_b.intrinsics), options)
    timings["pnp"] += time.perf_counter() - started
    started = time.perf_counter()
    try:
        scored = [(_consistency(view_a, T_a, cloud_a, view_b, T_b, cloud_b, options), T_b) for T_b in hypotheses]
        scored = [(score, T_b) for score, T_b in scored if score is not None]
        if not scored:
            return None
        _, T_b = max(scored, key=lambda item: item[0])
        T_b = _icp(cloud_a, T_a, cloud_b, T_b, options)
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
        tolerance = np.maximum(0.03, 0.02 * seen)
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
