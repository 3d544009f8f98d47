"""Extra views for camera-pose estimation: a sweep of frames linking the robots' cameras, and the
simulator side of the ``colmap`` camera-pose mode (``localize_robot_views``).

Two robot cameras tens of degrees apart around the object share too few correct feature matches
(see ``collabot.perception.pose_estimation``). The sweep stands in for a short video taken by a
camera carried around the object from robot 0's place to every other robot's place: frames at
mast height, looking at the object, a few degrees apart. Their poses are not given to the
estimator either; they only chain the robot views together, and the sweep says which views are
neighbours (a video's frame order), the only pairs worth matching in a room that looks the same
after a half turn.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import pairwise

import numpy as np

from collabot.perception.camera import LOOK_AT_HEIGHT, MAST_HEIGHT, CameraView, SceneRenderer, look_at
from collabot.perception.pose_estimation import (
    PoseEstimate,
    PoseEstimationOptions,
    apply_estimated_poses,
    estimate_camera_poses,
)
from collabot.sim.env import CollaborativeCarryEnv


@dataclass(frozen=True)
class Sweep:
    """Sweep frames, the view-id pairs to match (neighbours along the sweep, robots included) and
    the most two paired views can differ in orientation [deg], for the estimator's prior."""

    views: list[CameraView]
    pairs: list[tuple[int, int]]
    max_rotation_deg: float


def sweep_plan(cameras_xy: np.ndarray, target_xy: np.ndarray, step_deg: float) -> tuple[np.ndarray, list[list[int]]]:
    """Frame positions (F, 2) on arcs about ``target_xy`` from camera 0 to every other camera.

    Each camera is reached the shorter way round; cameras on the same side share one arc, whose
    radius is interpolated linearly in angle between the cameras it passes. Returns the positions
    and the arcs as camera numbers in order along them: ``0 .. N-1`` the given cameras, ``N + k``
    frame k.
    """
    offsets = cameras_xy - target_xy
    angles = np.arctan2(offsets[:, 1], offsets[:, 0])
    radii = np.hypot(offsets[:, 0], offsets[:, 1])
    relative = (angles - angles[0] + np.pi) % (2 * np.pi) - np.pi
    positions: list[np.ndarray] = []
    arcs = []
    for side in (relative[1:] >= 0, relative[1:] < 0):
        knots = np.concatenate([[0], 1 + np.flatnonzero(side)])
        knots = knots[np.argsort(np.abs(relative[knots]))]
        if len(knots) < 2:
            continue
        arc = [0]
        for start, end in pairwise(knots):
            span = relative[end] - relative[start]
            count = int(np.ceil(abs(np.degrees(span)) / step_deg))
            for k in range(1, count):
                fraction = k / count
                angle = angles[0] + relative[start] + fraction * span
                radius = radii[start] + fraction * (radii[end] - radii[start])
                arc.append(len(cameras_xy) + len(positions))
                positions.append(target_xy + radius * np.array([np.cos(angle), np.sin(angle)]))
            arc.append(int(end))
        arcs.append(arc)
    return np.array(positions).reshape(-1, 2), arcs


def capture_sweep_views(env: CollaborativeCarryEnv, target: np.ndarray, width: int, height: int,
                        fovy_deg: float = 60.0, step_deg: float = 5.0, reach: int = 2,
                        camera_height: float = MAST_HEIGHT) -> Sweep:
    """Sweep frames between the robots' mast cameras, at their height (``camera_height`` [m]) and
    looking where they look (``target``, p_init).

    Frame k gets view id ``robot count + k``; each view is paired with the ``reach`` next ones
    along its arc, so one frame that matches badly does not cut the chain.
    """
    cameras_xy = np.asarray(env.base_poses)[:, :2]
    positions, arcs = sweep_plan(cameras_xy, target[:2], step_deg)
    aim = target + np.array([0.0, 0.0, LOOK_AT_HEIGHT])
    renderer = SceneRenderer(env.mj_model, width, height, fovy_deg)
    try:
        views = [renderer.capture(env.mj_data, look_at(np.array([x, y, camera_height]), aim), len(cameras_xy) + k)
                 for k, (x, y) in enumerate(positions)]
    finally:
        renderer.close()
    pairs = [(arc[i], arc[j]) for arc in arcs for i in range(len(arc))
             for j in range(i + 1, min(i + 1 + reach, len(arc)))]
    # paired cameras look at the same point from at most ``reach`` steps apart round it; the
    # margin covers the tilt from changing radius
    return Sweep(views, pairs, max(45.0, 2.0 * reach * step_deg))


def localize_robot_views(env: CollaborativeCarryEnv, views: list[CameraView], target: np.ndarray,
                         camera_height: float = MAST_HEIGHT, step_deg: float = 5.0,
                         ) -> tuple[list[CameraView], PoseEstimate]:
    """The robot views with camera poses estimated from the images, robot 0's taken as known.

    Captures a sweep at the views' resolution and field of view and at the robots' camera height
    (``camera_height`` [m]), estimates every pose from robot 0's and substitutes them. Steps of
    5 deg registered every tested TABLE-2 scene at 320 × 240; 10 deg suffice at 640 × 480.
    Returns the views and the estimate (its timings, and the sweep frames' poses).

    Raises:
        StageFailure: (``perception``) some robot view could not be registered.
    """
    K = views[0].intrinsics
    fovy_deg = float(np.degrees(2 * np.arctan(K.height / 2 / K.fy)))
    sweep = capture_sweep_views(env, target, K.width, K.height, fovy_deg, step_deg, camera_height=camera_height)
    estimate = estimate_camera_poses([*views, *sweep.views], views[0].T_w_c, anchor=views[0].view_id,
                                     pairs=sweep.pairs,
                                     options=PoseEstimationOptions(max_pair_rotation_deg=sweep.max_rotation_deg))
    return apply_estimated_poses(views, estimate), estimate
