"""Capture from every robot's mast camera and perception of the object cloud from those images."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from collabot.perception.camera import LOOK_AT_HEIGHT, MAST_HEIGHT, CameraView, SceneRenderer, look_at
from collabot.perception.cloud import PointCloud
from collabot.perception.extra_views import localize_robot_views
from collabot.perception.fuse import cloud_quality, fuse_views, visible_surface
from collabot.perception.open_vocab import clipseg_segmenter
from collabot.perception.options import PerceptionOptions
from collabot.perception.pose_estimation import pose_errors
from collabot.perception.segment import geometric_segmenter, mask_iou, oracle_segmenter
from collabot.perception.sensor_noise import with_sensor_noise
from collabot.perception.size_prior import SizePrior
from collabot.sim.env import CollaborativeCarryEnv


@dataclass(frozen=True)
class PerceptionReport:
    """Per-stage times [s] and quality figures of one perception run."""

    capture_s: float
    segment_s: float
    fuse_s: float
    iou: tuple[float, ...]
    quality: dict[str, float]
    # with estimated camera poses: the largest position [m] and rotation [deg] error over the views
    pose_position_error_m: float = float("nan")
    pose_rotation_error_deg: float = float("nan")


def capture_robot_views(env: CollaborativeCarryEnv, target: np.ndarray, width: int, height: int,
                        fovy_deg: float = 60.0, camera_height: float = MAST_HEIGHT) -> list[CameraView]:
    """One view per robot from its mast camera (``camera_height`` [m] above the base), turned to
    look at ``target`` (p_init)."""
    renderer = SceneRenderer(env.mj_model, width, height, fovy_deg)
    views = []
    try:
        for robot in range(len(env.robot_indices)):
            x, y, _ = env.base_poses[robot]
            position = np.array([x, y, camera_height])
            aim = target + np.array([0.0, 0.0, LOOK_AT_HEIGHT])
            views.append(renderer.capture(env.mj_data, look_at(position, aim), robot))
    finally:
        renderer.close()
    return views


def perceive_from_cameras(
    env: CollaborativeCarryEnv, T_w_init: np.ndarray, category: str, prior: SizePrior, options: PerceptionOptions,
    surface: np.ndarray, rng: np.random.Generator | None = None,
) -> tuple[PointCloud, PerceptionReport, list[CameraView]]:
    """Capture, segment and fuse; quality against the true surface samples (S, 3); the views too.

    ``category`` prompts the open-vocabulary segmenter; ``prior`` (the task's object's size) is what
    the geometric one keeps.

    The options' sensor errors (depth noise, believed camera poses) are drawn from ``rng``; the
    camera pose error columns then report the believed poses' error.
    """
    started = time.perf_counter()
    views = capture_robot_views(env, T_w_init[:3, 3], options.image_width, options.image_height, options.fovy_deg,
                                options.camera_height_m)
    truth_poses = {view.view_id: view.T_w_c for view in views}
    if options.camera_poses == "colmap":
        views, _ = localize_robot_views(env, views, T_w_init[:3, 3], options.camera_height_m)
    noisy = bool(options.depth_noise_std_m or options.camera_pose_noise_m or options.camera_pose_noise_deg)
    if noisy:
        views = with_sensor_noise(views, options.depth_noise_std_m, options.camera_pose_noise_m,
                                  options.camera_pose_noise_deg, rng or np.random.default_rng(0))
    pose_error = (float("nan"), float("nan"))
    if options.camera_poses == "colmap" or noisy:
        positions, angles = pose_errors([v.T_w_c for v in views], [truth_poses[v.view_id] for v in views])
        pose_error = (float(np.max(positions)), float(np.max(angles)))
    captured = time.perf_counter()
    object_geoms = {g for g in range(env.mj_model.ngeom) if env.mj_model.geom_bodyid[g] == env.object_body_id}
    truth = oracle_segmenter(object_geoms)
    if options.segmenter == "oracle":
        segment = truth
    elif options.segmenter == "geometric":
        segment = geometric_segmenter(prior)
    else:
        segment = clipseg_segmenter(options.open_vocab_checkpoint, options.open_vocab_threshold)
    masks = [segment(view, category) for view in views]
    segmented = time.perf_counter()
    cloud = fuse_views(views, masks)
    fused = time.perf_counter()
    iou = tuple(mask_iou(mask, truth(view, category)) for view, mask in zip(views, masks, strict=True))
    quality = cloud_quality(cloud, surface, visible=visible_surface(surface, views))
    report = PerceptionReport(captured - started, segmented - captured, fused - segmented, iou, quality, *pose_error)
    return cloud, report, views
