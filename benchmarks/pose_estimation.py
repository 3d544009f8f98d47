"""Camera poses recovered from the images (the colmap camera-pose mode) against the simulator's.

Usage: ``.venv/bin/python benchmarks/pose_estimation.py [--seeds 0 1 2 3 4] [--width 320 --height 240]
[--step 5] [--depth-noise K --agree 0.05 0.05] [--robot-views-only]``.

Each TABLE-2 scene renders the robots' mast views and a sweep of frames between them; robot 0's
camera pose is the anchor, every other pose is estimated (``estimate_camera_poses``) and compared
with the simulator's. ``--robot-views-only`` tries the robot views alone, every pair matched
(the mode without extra views). ``--depth-noise K`` adds Gaussian depth noise of std K·z² [m]
(stereo-like; K = 0.002 is 1.8 cm at 3 m), for which the depth agreement must widen (``--agree``).
The fused object cloud (oracle masks) is compared with estimated and with simulator poses.
Times are wall-clock on this machine.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from collabot.config import load_task
from collabot.errors import StageFailure
from collabot.perception import sample_object_cloud
from collabot.perception.capture import capture_robot_views
from collabot.perception.extra_views import capture_sweep_views
from collabot.perception.fuse import cloud_quality, fuse_views
from collabot.perception.options import PerceptionOptions
from collabot.perception.pose_estimation import (
    PoseEstimationOptions,
    apply_estimated_poses,
    estimate_camera_poses,
    pose_errors,
)
from collabot.perception.segment import oracle_segmenter
from collabot.pipeline.options import StageOptions
from collabot.scene import sample_scene
from collabot.sim.env import make_env

ROOT = Path(__file__).resolve().parents[1]
STEPS = ("extract", "match", "pnp", "verify_refine")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    parser.add_argument("--width", type=int, default=320)
    parser.add_argument("--height", type=int, default=240)
    parser.add_argument("--step", type=float, default=5.0, help="sweep step round the object [deg]")
    parser.add_argument("--depth-noise", type=float, default=0.0, help="K of the depth noise std K·z² [m]")
    parser.add_argument("--agree", type=float, nargs=2, default=None, metavar=("M", "FRACTION"),
                        help="depth agreement: the larger of M [m] and FRACTION of the depth")
    parser.add_argument("--robot-views-only", action="store_true")
    args = parser.parse_args()
    task = load_task(ROOT / "configs" / "tasks" / "table2.yaml")
    camera = PerceptionOptions()
    sweep_text = "no sweep" if args.robot_views_only else f"sweep step {args.step:g}°"
    print(f"TABLE-2, {args.width}×{args.height}, fovy {camera.fovy_deg}°, {sweep_text}, "
          f"depth noise {args.depth_noise:g}·z²; anchor: robot 0's camera")
    print(f"{'seed':<5}{'views':>6}{'capture':>9}" + "".join(f"{s:>14}" for s in STEPS) + f"{'total [s]':>11}"
          f"{'robot errors [cm / deg]':>30}{'worst frame':>13}{'chamfer est/sim [mm]':>22}")
    registered = total = 0
    robot_errors: list[tuple[float, float]] = []
    for seed in args.seeds:
        scene = sample_scene(task, seed)
        env = make_env(scene, task.robot, StageOptions().sim)
        target = scene.T_w_init[:3, 3]
        started = time.perf_counter()
        robots = capture_robot_views(env, target, args.width, args.height, camera.fovy_deg, camera.camera_height_m)
        if args.robot_views_only:
            extra, pairs, options = [], None, PoseEstimationOptions()
        else:
            sweep = capture_sweep_views(env, target, args.width, args.height, camera.fovy_deg, args.step,
                                        camera_height=camera.camera_height_m)
            extra, pairs = sweep.views, sweep.pairs
            options = PoseEstimationOptions(max_pair_rotation_deg=sweep.max_rotation_deg)
        capture_s = time.perf_counter() - started
        if args.agree:
            options = replace(options, agree_m=args.agree[0], agree_fraction=args.agree[1])
        views = _with_depth_noise([*robots, *extra], args.depth_noise, np.random.default_rng(seed))
        started = time.perf_counter()
        estimate = estimate_camera_poses(views, views[0].T_w_c, anchor=views[0].view_id, pairs=pairs,
                                         options=options)
        estimate_s = time.perf_counter() - started

        cells = []
        for view in views[1:len(robots)]:
            total += 1
            if view.view_id not in estimate.T_w_c:
                cells.append(f"{view.view_id}: none")
                continue
            registered += 1
            (position,), (angle,) = pose_errors([estimate.T_w_c[view.view_id]], [view.T_w_c])
            robot_errors.append((position, angle))
            cells.append(f"{view.view_id}: {100 * position:.1f} / {angle:.2f}")
        frames = [v for v in extra if v.view_id in estimate.T_w_c]
        frame_errors = pose_errors([estimate.T_w_c[v.view_id] for v in frames], [v.T_w_c for v in frames])[0]
        worst = f"{100 * frame_errors.max():.1f} cm" if frames else "-"
        chamfer = _chamfer_with_estimated_and_true_poses(env, scene, robots, estimate)
        env.close()
        print(f"{seed:<5}{len(views):>6}{capture_s:>9.2f}" + "".join(f"{estimate.timings[s]:>14.2f}" for s in STEPS)
              + f"{estimate_s:>11.2f}{', '.join(cells):>30}{worst:>13}{chamfer:>22}")
    print(f"robot views registered: {registered} of {total}")
    if robot_errors:
        positions, angles = np.array(robot_errors).T
        print(f"registered robot views: position error median {100 * np.median(positions):.2f} cm, "
              f"max {100 * positions.max():.2f} cm; rotation error median {np.median(angles):.3f}°, "
              f"max {angles.max():.3f}°")


def _with_depth_noise(views: list, k: float, rng: np.random.Generator) -> list:
    """The views with std ``k``·z² Gaussian noise on their depth (unchanged for k = 0)."""
    if k == 0:
        return views
    return [replace(v, depth=np.where(v.depth > 0, v.depth + k * v.depth**2 * rng.standard_normal(v.depth.shape),
                                      0.0).astype(np.float32)) for v in views]


def _chamfer_with_estimated_and_true_poses(env, scene, robots: list, estimate) -> str:
    """Chamfer distance [mm] of the cloud fused with estimated poses and with the simulator's."""
    try:
        posed = apply_estimated_poses(robots, estimate)
    except StageFailure:  # a robot view is not registered: no cloud to compare
        return "-"
    object_geoms = {g for g in range(env.mj_model.ngeom) if env.mj_model.geom_bodyid[g] == env.object_body_id}
    masks = [oracle_segmenter(object_geoms)(view, scene.object.category) for view in robots]
    surface = sample_object_cloud(scene.object, scene.T_w_init, 20000, 0.0, np.random.default_rng(0)).points
    estimated = cloud_quality(fuse_views(posed, masks), surface)["chamfer_m"]
    true = cloud_quality(fuse_views(robots, masks), surface)["chamfer_m"]
    return f"{1000 * estimated:.1f} / {1000 * true:.1f}"


if __name__ == "__main__":
    main()
