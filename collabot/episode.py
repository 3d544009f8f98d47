"""One episode as a chain of stage functions (no orchestrator).

Each function takes typed inputs and returns a typed output, so ``tasks/`` can wrap each one
as a cached Prefect task and ``run_episode`` can call them directly (CLI, benchmarks).
A ``StageFailure`` ends the episode with its failure category; it is a result, not a crash.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from collabot.config import (
    GraspOptions,
    PerceptionOptions,
    PlanningOptions,
    RobotSpecConfig,
    SelectionOptions,
    SimOptions,
    StageOptions,
    TaskConfig,
)
from collabot.errors import StageFailure
from collabot.geometry import invert_transform, rotation_vector
from collabot.grasping import (
    ROBOTIQ_2F85,
    Candidate,
    GraspPose,
    Selection,
    generate_edge_candidates,
    select_grasps,
)
from collabot.grasping.candidates import estimate_center_of_mass
from collabot.grasping.metrics import evaluate_grasps
from collabot.grasping.numbered_image import NumberedImage, draw_numbered_candidates, png_bytes, read_png
from collabot.grasping.refine import align_with_turn_axis, refine_for_balance
from collabot.perception import PointCloud, sample_object_cloud
from collabot.perception.camera import CameraIntrinsics
from collabot.perception.capture import PerceptionReport, perceive_from_cameras
from collabot.planning.context import PlanningContext
from collabot.planning.grasp_ik import GraspConfiguration, solve_grasp_configurations
from collabot.planning.plan import Plan, plan_motion
from collabot.result import EpisodeResult
from collabot.scene import Scene, sample_scene
from collabot.sim.env import CollaborativeCarryEnv
from collabot.sim.outcome import Judgement, judge_rollout
from collabot.sim.rollout import ControlObserver, RolloutRecord, rollout
from collabot.vlm.constraints import rule_based_constraints
from collabot.vlm.prompt import grasp_selection_prompt
from collabot.vlm.providers import ProviderConfig, load_provider_config, provider_from_config
from collabot.vlm.select import VLMSelection, select_with_provider

PERCEPTION_TOLERANCE_M = 0.10
# a dominant flat top (a table's top, a chair's seat) locates the centre of mass
FLAT_TOP_CATEGORIES = frozenset({"table", "desk", "bench", "chair", "stool"})
# a back behind the seat (on −y) moves the centre of mass off the seat's centre
BACK_HEAVY_CATEGORIES = frozenset({"chair"})


@dataclass(frozen=True)
class PlannedMotion:
    """IK and planning output: grasp configurations, the timed plan, wall times [s] of building the
    planning model and of the IK, and the grasp set planned with (the selection's first, or the
    next-best one that could be planned after ``grasp_sets_tried - 1`` failures)."""

    configs: tuple[GraspConfiguration, ...]
    plan: Plan
    ik_s: float
    model_s: float
    labels: tuple[int, ...] = ()
    grasps: tuple[GraspPose, ...] = ()
    grasp_sets_tried: int = 1


def make_env(scene: Scene, robot: RobotSpecConfig, sim: SimOptions) -> CollaborativeCarryEnv:
    """A freshly reset environment of the scene (cameras and video render with their own
    ``mujoco.Renderer``, so robosuite's offscreen renderer is never built)."""
    env = CollaborativeCarryEnv(scene.object, scene.T_w_init, scene.base_poses, arm=robot.arm, base=robot.base,
                                gripper=robot.gripper, torso_height=robot.torso_height_m, timestep=sim.timestep_s,
                                noslip_iterations=sim.noslip_iterations, obstacles=scene.obstacles)
    env.reset()
    return env


@dataclass(frozen=True)
class CameraRecord:
    """One robot camera's capture as later stages need it: pose, intrinsics and the stored RGB image."""

    view_id: int
    T_w_c: np.ndarray
    intrinsics: CameraIntrinsics
    image_file: str


@dataclass(frozen=True)
class Perception:
    """The object cloud, the centre of mass estimated from it (object frame [m]; what every later
    stage uses) and, for camera perception, its timings, quality figures and cameras."""

    cloud: PointCloud
    center_of_mass_o: np.ndarray
    report: PerceptionReport | None
    cameras: tuple[CameraRecord, ...] = ()


def perceive(scene: Scene, robot: RobotSpecConfig, options: PerceptionOptions, sim: SimOptions,
             store_image: Callable[[np.ndarray], str] | None = None) -> Perception:
    """The object cloud P_obj; ``perception`` failure if it is empty or off the object.

    ``store_image`` keeps each camera's RGB image (returning where it went), for the numbered
    candidate image drawn later; without it the cameras are recorded with no image.
    """
    rng = np.random.default_rng([scene.seed, 1])
    report, cameras = None, ()
    if options.source == "mesh":
        cloud = sample_object_cloud(scene.object, scene.T_w_init, options.num_points, options.noise_std_m, rng)
    else:
        surface = sample_object_cloud(scene.object, scene.T_w_init, 20000, 0.0, rng).points
        cloud, report, views = perceive_from_cameras(
            make_env(scene, robot, sim), scene.T_w_init, scene.object.category, options, surface)
        cameras = tuple(CameraRecord(view.view_id, view.T_w_c, view.intrinsics,
                                     store_image(view.rgb) if store_image else "") for view in views)
    if len(cloud.points) == 0:
        raise StageFailure("perception", "the object cloud is empty")
    # the check compares the object centre the later stages will use (the top outline's centroid)
    # with the true one: a raw point centroid is biased wherever cameras saw one side only
    try:
        estimate = estimate_center_of_mass(cloud, scene.T_w_init,
                                           flat_top=scene.object.category in FLAT_TOP_CATEGORIES,
                                           depth_from_cloud=scene.object.category in BACK_HEAVY_CATEGORIES)
    except StageFailure:
        raise StageFailure("perception", "no object top found in the cloud") from None
    if np.linalg.norm(estimate[:2] - scene.object.center_of_mass[:2]) > PERCEPTION_TOLERANCE_M:
        raise StageFailure("perception", "the perceived object centre is more than 10 cm off the object's")
    return Perception(cloud, estimate, report, cameras)


def propose_candidates(scene: Scene, cloud: PointCloud, options: GraspOptions, count: int) -> list[Candidate]:
    """K numbered grasp candidates on the object, from the analytic rim sampler or from LoGNet."""
    if options.source == "lognet":
        # torch is imported only here: episodes with analytic candidates never pay its import time
        from collabot.grasping.lognet import load_checkpoint
        from collabot.grasping.lognet_candidates import generate_lognet_candidates

        model, _ = load_checkpoint(Path(options.checkpoint))
        return generate_lognet_candidates(cloud, scene.T_w_init, model, ROBOTIQ_2F85, count,
                                          options.reference_spacing_m, options.crop_half_size_m, options.friction,
                                          np.random.default_rng([scene.seed, 3]))
    # the rim sampler works with the top horizontal: run it in the object frame (a tilted table's too)
    return generate_edge_candidates(cloud.transformed(invert_transform(scene.T_w_init)), np.eye(4), ROBOTIQ_2F85,
                                    count, options.edge_spacing_m, options.finger_depth_m, options.friction)


def number_candidates(scene: Scene, perception: Perception, candidates: list[Candidate]) -> NumberedImage | None:
    """The K labels drawn on the image of the view the candidates belong to (s_i), if it was kept."""
    if not candidates:
        return None
    camera = next((c for c in perception.cameras if c.view_id == candidates[0].view_id and c.image_file), None)
    if camera is None:
        return None
    return draw_numbered_candidates(read_png(Path(camera.image_file)), candidates, scene.T_w_init, camera.T_w_c,
                                    camera.intrinsics)


def choose_grasps(scene: Scene, com_o: np.ndarray, candidates: list[Candidate], options: SelectionOptions,
                  numbered_png: bytes | None = None, provider: ProviderConfig | None = None) -> Selection:
    """N labels from the configured selector (with the perceived, not the simulator's, centre of mass),
    or from the VLM ``provider`` looking at ``numbered_png``.

    Raises:
        StageFailure: ``local_grasp`` with fewer than N candidates; ``vlm_error`` when the VLM gave no
            valid answer after its retries, or has no image to look at.
    """
    if provider is None:
        rng = np.random.default_rng([scene.seed, 2])
        axis = turn_axis_o(scene)
        if axis is not None:
            # the model-free selectors do not read the instruction: to turn the object over, the
            # grasps must face each other along the turn axis (the paper's VLM reasons this from
            # the task), so they choose among those when there are enough
            facing = [c for c in candidates if abs(c.grasp.approach @ axis) > 0.9]
            candidates = facing if len(facing) >= scene.num_robots else candidates
        return select_grasps(options.selector, candidates, scene.num_robots, com_o, rng, options.friction)
    if len(candidates) < scene.num_robots:
        raise StageFailure("local_grasp", f"{len(candidates)} collision-free candidates for {scene.num_robots} robots")
    if numbered_png is None:
        raise StageFailure("vlm_error", "no numbered image to show the VLM (it needs camera perception)")
    answer = ask_vlm(scene, len(candidates), numbered_png, provider, options.prompt_variant)
    if answer.labels is None:
        raise StageFailure("vlm_error", f"{provider.model}: {answer.error}")
    return Selection(labels=answer.labels, selector=f"vlm:{provider.model}", raw_response=answer.responses[-1],
                     parse_status=f"ok after {answer.attempts} attempt(s)", score=float("nan"))


def ask_vlm(scene: Scene, num_candidates: int, numbered_png: bytes, provider: ProviderConfig,
            variant: str) -> VLMSelection:
    """The VLM's labels for the scene's N robots among K numbered candidates (prompt ``variant``)."""
    prompt = grasp_selection_prompt(variant, scene.instruction, scene.object.category, scene.num_robots,
                                    num_candidates)
    return select_with_provider(provider_from_config(provider), prompt, numbered_png, scene.num_robots,
                                num_candidates)


def refine(scene: Scene, cloud: PointCloud, com_o: np.ndarray, candidates: list[Candidate], selection: Selection,
           options: GraspOptions) -> list[GraspPose]:
    """The selected candidates' grasps, slid along their edges to balance the object (and, when
    the task turns it over, to put the grasp line over its centre of mass across the turn axis)."""
    by_label = {c.label: c for c in candidates}
    grasps = [by_label[label].grasp for label in selection.labels]
    balanced = refine_for_balance(grasps, cloud, scene.T_w_init, com_o, ROBOTIQ_2F85, options.friction)
    axis = turn_axis_o(scene)
    if axis is None:
        return balanced
    return align_with_turn_axis(balanced, cloud, scene.T_w_init, com_o, axis, ROBOTIQ_2F85, options.friction)


def turn_axis_o(scene: Scene) -> np.ndarray | None:
    """Unit object-frame axis about which the task turns the object over (Flip Chr, Tilted TABLE),
    None when it stays upright (turning about z only)."""
    turn = rotation_vector(scene.T_w_init[:3, :3].T @ scene.T_w_end[:3, :3])
    turn[2] = 0.0
    return turn / np.linalg.norm(turn) if np.linalg.norm(turn) > np.deg2rad(10.0) else None


def plan(scene: Scene, grasps: list[GraspPose], selection: Selection, robot: RobotSpecConfig,
         planning: PlanningOptions, sim: SimOptions,
         refine_labels: Callable[[tuple[int, ...]], list[GraspPose]] | None = None) -> PlannedMotion:
    """Multi-robot IK, stage 1 and stage 2 on the simulated model.

    When the chosen set has no IK solution or no carry, the selection's next-best sets are tried
    in order (``refine_labels`` turns labels into refined grasps); the first failure is raised if
    none can be planned.
    """
    started = time.perf_counter()
    ctx = PlanningContext.from_env(make_env(scene, robot, sim))
    model_s = time.perf_counter() - started
    attempts: list[tuple[tuple[int, ...], list[GraspPose] | None]] = [(selection.labels, grasps)]
    if refine_labels is not None:
        attempts += [(labels, None) for labels in selection.alternatives]
    first: StageFailure | None = None
    ik_s = 0.0
    for tried, (labels, chosen) in enumerate(attempts, start=1):
        try:
            chosen = chosen if chosen is not None else refine_labels(labels)
            started = time.perf_counter()
            configs = solve_grasp_configurations(ctx, chosen, labels, scene.T_w_init, robot.base_standoff_m,
                                                 planning.pregrasp_offset_m, planning.ik_restarts,
                                                 payload_n=scene.object.mass * 9.81 / scene.num_robots,
                                                 max_torque_fraction=robot.max_torque_fraction)
            ik_s += time.perf_counter() - started
            motion_plan = plan_motion(ctx, scene, configs, planning, sim.grip_close_s, sim.settle_s)
        except StageFailure as failure:
            if failure.category not in ("ik_infeasible", "planning_stage2"):
                raise
            first = first or failure
            continue
        return PlannedMotion(tuple(configs), motion_plan, ik_s, model_s, tuple(labels), tuple(chosen), tried)
    raise first


def simulate(scene: Scene, motion: PlannedMotion, robot: RobotSpecConfig, sim: SimOptions,
             video: Path | None = None,
             observer: Callable[[CollaborativeCarryEnv], ControlObserver] | None = None) -> RolloutRecord:
    """robosuite physics rollout of the plan, optionally recording a video.

    ``observer`` builds the rollout's ``on_control`` observer for the new environment (a
    demonstration recorder: ``collabot.baselines.demonstrations``).
    """
    env = make_env(scene, robot, sim)
    on_control = observer(env) if observer is not None else None
    if video is None:
        return rollout(env, motion.plan.trajectory, on_control=on_control)
    from collabot.sim.video import VideoRecorder

    with VideoRecorder(env, video) as recorder:
        return rollout(env, motion.plan.trajectory, on_frame=recorder.capture, frame_every_s=1.0 / recorder.fps,
                       on_control=on_control)


def judge(scene: Scene, task: TaskConfig, stages: StageOptions, record: RolloutRecord) -> Judgement:
    """The rollout checks of PROTOCOL.md with the task's tolerances and its instruction's path constraint
    (offline rules: the keep-level tasks)."""
    success = stages.success if task.angle_tolerance_deg is None else \
        stages.success.model_copy(update={"angle_tolerance_deg": task.angle_tolerance_deg})
    keep_level = rule_based_constraints(task.instruction).keep_level
    return judge_rollout(record, scene.T_w_end, success, keep_level=keep_level)


def run_episode(
    task: TaskConfig, stages: StageOptions, seed: int, episode: int = 0, video: Path | None = None,
    progress: Callable[[str], None] | None = None, object_seed: int | None = None,
) -> EpisodeResult:
    """Every stage in order; a StageFailure becomes the result's failure category (``object_seed``:
    the shared object instance, as ``sample_scene``)."""
    timings: dict[str, float] = {}
    partial: dict = {}

    def timed(stage: str, fn: Callable, *args):
        if progress is not None:
            progress(stage)
        started = time.perf_counter()
        out = fn(*args)
        timings[stage] = time.perf_counter() - started
        return out

    scene = timed("scene", sample_scene, task, seed, object_seed)
    try:
        perception = timed("perception", perceive, scene, task.robot, stages.perception, stages.sim)
        cloud = perception.cloud
        partial["perception"] = perception
        candidates = timed("candidates", propose_candidates, scene, cloud, stages.grasping, task.num_candidates)
        partial["num_candidates"] = len(candidates)
        com_o = perception.center_of_mass_o
        numbered = number_candidates(scene, perception, candidates)
        provider = load_provider_config(Path(stages.selection.provider)) if stages.selection.provider else None
        selection = timed("selection", choose_grasps, scene, com_o, candidates, stages.selection,
                          png_bytes(numbered.image) if numbered else None, provider)
        partial["selected_labels"] = " ".join(map(str, selection.labels))
        grasps = timed("refine", refine, scene, cloud, com_o, candidates, selection, stages.grasping)
        partial["grasps"] = grasps
        motion = timed("plan", plan, scene, grasps, selection, task.robot, stages.planning, stages.sim,
                       lambda labels: refine(scene, cloud, com_o, candidates, replace(selection, labels=labels),
                                             stages.grasping))
        record = timed("rollout", simulate, scene, motion, task.robot, stages.sim, video)
    except StageFailure as failure:
        timings.pop("plan", None)
        return summarize(scene, task, stages, episode, timings, failure=failure, **partial)
    timings.pop("plan")
    return summarize(scene, task, stages, episode, timings, motion=motion, record=record, **partial)


def summarize(
    scene: Scene, task: TaskConfig, stages: StageOptions, episode: int, timings: dict[str, float],
    motion: PlannedMotion | None = None, record: RolloutRecord | None = None, failure: StageFailure | None = None,
    num_candidates: int = 0, selected_labels: str = "", perception: Perception | None = None,
    grasps: list[GraspPose] | None = None, numbered_image: str = "",
) -> EpisodeResult:
    """Assemble the EpisodeResult from whatever stages ran (the grasp set planned with, when the
    planner fell back on a next-best one)."""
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
        return EpisodeResult(success=False, failure_category=category, failure_reason=reason, timings=timings,
                             **common)
    verdict = judge(scene, task, stages, record)
    return EpisodeResult(
        success=verdict.success, failure_category=verdict.category, failure_reason=verdict.reason,
        final_position_error_m=verdict.position_error_m, final_angle_error_deg=verdict.angle_error_deg,
        max_slip_m=record.max_slip_m, max_tilt_deg=record.max_tilt_deg, lift_height_m=record.lift_height_m,
        chain_drift_m=record.chain_position_drift_m, chain_drift_deg=record.chain_rotation_drift_deg,
        planned_chain_error_m=motion.plan.closed_chain_position_error,
        object_path_length_m=motion.plan.object_path_length_m, grasp_sets_tried=motion.grasp_sets_tried,
        max_contact_force_n=record.max_contact_force_n, grip_force_n=record.grip_force_n,
        sim_time_s=record.sim_time_s, timings=timings, **common,
    )
