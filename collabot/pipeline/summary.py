"""The episode's result row: the rollout judged by PROTOCOL.md's checks, with every stage's figures."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from collabot.errors import StageFailure
from collabot.grasping import GraspPose
from collabot.grasping.metrics import evaluate_grasps
from collabot.pipeline.options import StageOptions
from collabot.pipeline.steps import PLANNING_FALLBACK, Perception, PlannedMotion
from collabot.result import EpisodeResult
from collabot.scene import Scene
from collabot.scene.options import TaskConfig
from collabot.sim.outcome import Judgement, judge_rollout
from collabot.sim.rollout import RolloutRecord
from collabot.vlm.constraints import (
    DEFAULT_TILT_TOLERANCE_DEG,
    NO_TILT_LIMIT_DEG,
    MotionConstraints,
    rule_based_constraints,
)


def judge(scene: Scene, task: TaskConfig, stages: StageOptions, record: RolloutRecord) -> Judgement:
    """The rollout checks of PROTOCOL.md with the task's tolerances and its motion constraints."""
    success = stages.success if task.angle_tolerance_deg is None else \
        stages.success.model_copy(update={"angle_tolerance_deg": task.angle_tolerance_deg})
    constraints = task_constraints(task)
    return judge_rollout(record, scene.T_w_end, success,
                         tilt_limit_deg=constraints.tilt_tolerance_deg if constraints.keep_level else None)


def task_constraints(task: TaskConfig) -> MotionConstraints:
    """The task's motion constraints: what its file sets (``constraints``; a tilt limit asks for a
    level carry), the rest from its instruction (the offline rules: a level carry within 10°, or
    the angle it names, unless it turns the object over or stands it up)."""
    said, own = rule_based_constraints(task.instruction), task.constraints
    keep_level = own.keep_level if own.keep_level is not None else (own.tilt_limit_deg is not None or said.keep_level)
    tilt = own.tilt_limit_deg or (said.tilt_tolerance_deg if said.keep_level else DEFAULT_TILT_TOLERANCE_DEG)
    if not keep_level:
        return replace(said, keep_level=False, tilt_tolerance_deg=NO_TILT_LIMIT_DEG)
    return replace(said, keep_level=True, tilt_tolerance_deg=tilt, keep_z_up=True)


def summarize(
    scene: Scene, task: TaskConfig, stages: StageOptions, episode: int, timings: dict[str, float],
    motion: PlannedMotion | None = None, record: RolloutRecord | None = None, failure: StageFailure | None = None,
    num_candidates: int = 0, selected_labels: str = "", perception: Perception | None = None,
    grasps: list[GraspPose] | None = None, numbered_image: str = "",
) -> EpisodeResult:
    """Assemble the EpisodeResult from whatever stages ran (the grasp set planned with, when the
    planner fell back on a next-best one; a planning failure says how many sets it tried)."""
    if motion is not None and motion.grasps:
        grasps, selected_labels = list(motion.grasps), " ".join(map(str, motion.labels))
    source = stages.perception.source
    common = dict(
        task=task.name, episode=episode, seed=scene.seed, object_id=scene.object.id,
        object_mass_kg=scene.object.mass, num_robots=scene.num_robots,
        perception_source=source if source == "mesh" else
        f"{source}:{stages.perception.segmenter}:{stages.perception.camera_poses}-poses",
        selector=f"vlm:{stages.selection.provider}" if stages.selection.provider else stages.selection.selector,
        num_candidates=num_candidates, selected_labels=selected_labels,
        numbered_image=numbered_image,
    )
    if perception is not None and perception.report is not None:
        report = perception.report
        common.update(camera_pose_error_m=report.pose_position_error_m,
                      camera_pose_error_deg=report.pose_rotation_error_deg)
        common.update(segmentation_iou=float(np.mean(report.iou)), cloud_accuracy_m=report.quality["accuracy_m"],
                      cloud_chamfer_m=report.quality["chamfer_m"], cloud_coverage=report.quality["coverage"],
                      cloud_chamfer_visible_m=report.quality.get("chamfer_visible_m", float("nan")),
                      cloud_coverage_visible=report.quality.get("coverage_visible", float("nan")),
                      cloud_points=len(perception.cloud.points))
        timings = {**timings, "capture": report.capture_s, "segment": report.segment_s, "fuse": report.fuse_s}
    if grasps:
        metrics = evaluate_grasps(grasps, scene.object.center_of_mass, scene.object.mass, stages.grasping.friction,
                                  gravity_o=scene.T_w_init[:3, :3].T @ np.array([0.0, 0.0, -1.0]))
        common.update(grasp_omega=metrics.omega, grasp_msv=metrics.msv, grasp_f_max=metrics.f_max,
                      grasp_metric_status=metrics.status)
    if motion is not None:
        timings = {**timings, "model": motion.model_s, "ik": motion.ik_s, "stage1": motion.plan.stage1_s,
                   "stage2": motion.plan.stage2_s}
    if failure is not None or motion is None or record is None:
        reason = failure.reason if failure else "incomplete"
        category = failure.category if failure else "planning_stage1"
        tried = failure.attempts if failure and category in PLANNING_FALLBACK else 0
        return EpisodeResult(success=False, failure_category=category, failure_reason=reason, timings=timings,
                             grasp_sets_tried=tried, **common)
    verdict = judge(scene, task, stages, record)
    return EpisodeResult(
        success=verdict.success, failure_category=verdict.category, failure_reason=verdict.reason,
        final_position_error_m=verdict.position_error_m, final_angle_error_deg=verdict.angle_error_deg,
        max_slip_m=record.max_slip_m, max_tilt_deg=record.max_tilt_deg, lift_height_m=record.lift_height_m,
        chain_drift_m=record.chain_position_drift_m, chain_drift_deg=record.chain_rotation_drift_deg,
        planned_chain_error_m=motion.plan.closed_chain_position_error,
        object_path_length_m=motion.plan.object_path_length_m, grasp_sets_tried=motion.grasp_sets_tried,
        max_contact_force_n=record.max_contact_force_n, grip_force_n=record.grip_force_n,
        load_share_max=max(record.load_shares, default=float("nan")),
        interaction_force_median_n=record.interaction_force_n[0], interaction_force_max_n=record.interaction_force_n[1],
        interaction_torque_median_nm=record.interaction_torque_nm[0],
        interaction_torque_max_nm=record.interaction_torque_nm[1],
        load_shares=" ".join(f"{share:.3f}" for share in record.load_shares),
        recoveries=len(record.recoveries), recovery_log="; ".join(record.recoveries),
        sim_time_s=record.sim_time_s, timings=timings, **common,
    )
