"""The stage functions of one episode: typed inputs in, a typed output out (no orchestrator).

``collabot.pipeline.table`` declares each one as a stage (its inputs, output and version); the
cached Prefect tasks and the in-process runner are both made from that table. A ``StageFailure``
ends the episode with its failure category; it is a result, not a crash.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from collabot.errors import StageFailure, TransientFailure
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
from collabot.grasping.numbered_image import NumberedCandidates, draw_numbered_candidates, png_bytes, read_png
from collabot.grasping.options import GraspOptions, SelectionOptions
from collabot.grasping.refine import align_with_turn_axis, refine_for_balance
from collabot.objects import family_ranges
from collabot.objects.options import ObjectSpec
from collabot.perception import PointCloud, sample_object_cloud
from collabot.perception.camera import CameraIntrinsics
from collabot.perception.capture import PerceptionReport, perceive_from_cameras
from collabot.perception.options import PerceptionOptions
from collabot.perception.size_prior import size_prior
from collabot.pipeline.recovery import Recovery, Run, carry_with_recovery
from collabot.planning.context import PlanningContext
from collabot.planning.grasp_ik import GraspConfiguration, GraspIKRequest, solve_grasp_configurations
from collabot.planning.options import PlanningOptions
from collabot.planning.placement import placement_tiers
from collabot.planning.plan import Plan, is_level_carry, plan_motion
from collabot.robots.options import RobotSpecConfig
from collabot.scene import Scene
from collabot.scene.options import StartPose
from collabot.sim.env import CollaborativeCarryEnv
from collabot.sim.env_pool import scene_env
from collabot.sim.options import ComplianceOptions, PerturbationOptions, RecoveryOptions, SimOptions
from collabot.sim.perturbation import perturb_object
from collabot.sim.rollout import ControlObserver, RolloutRecord, rollout
from collabot.vlm.prompt import grasp_selection_prompt
from collabot.vlm.providers import ProviderConfig, provider_from_config
from collabot.vlm.select import VLMSelection, select_with_provider

BlobWriter = Callable[[bytes, str], str]
"""Stores binary output (bytes, file suffix) in the stage's blob folder and returns its path."""

PERCEPTION_TOLERANCE_M = 0.10
PLANNING_FALLBACK = frozenset({"ik_infeasible", "planning_stage1", "planning_stage2"})
"""Failures of one grasp set after which the planner tries the next-best set."""
FALLBACK_POOL = 30
"""Next-best label sets a model-free selection ranks for the planner. It tries at most
``SelectionOptions.grasp_sets`` of them, skipping, without counting them, the sets that hold every
grasp an earlier failure depended on: the ranking's next sets mostly share the best grasps, so
without the skip one grasp whose gripper meets the object spends every try."""
# a dominant flat top (a table's top, a chair's seat) locates the centre of mass
FLAT_TOP_CATEGORIES = frozenset({"table", "desk", "bench", "chair", "stool"})
# a back behind the seat (on −y) moves the centre of mass off the seat's centre
BACK_HEAVY_CATEGORIES = frozenset({"chair"})
# a drawer pedestal at one end (either) moves it along the top's length: the family's model places it
PEDESTAL_FAMILY = "desk"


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


def perceive(scene: Scene, obj: ObjectSpec, start: StartPose, robot: RobotSpecConfig, options: PerceptionOptions,
             sim: SimOptions, store_image: BlobWriter | None = None) -> Perception:
    """The object cloud P_obj; ``perception`` failure if it is empty or off the object.

    ``obj`` and ``start`` are what the task says of the object (its family's ranges, how it rests):
    the geometric segmenter's size prior, not the instance the scene drew.

    ``store_image`` keeps each camera's RGB image as a PNG (returning where it went), for the
    numbered candidate image drawn later; without it the cameras are recorded with no image.
    """
    rng = np.random.default_rng([scene.seed, 1])
    report, cameras = None, ()
    if options.source == "mesh":
        cloud = sample_object_cloud(scene.object, scene.T_w_init, options.num_points, options.noise_std_m, rng)
    else:
        surface = sample_object_cloud(scene.object, scene.T_w_init, 20000, 0.0, rng).points
        with scene_env(scene, robot, sim) as env:
            cloud, report, views = perceive_from_cameras(
                env, scene.T_w_init, scene.object.category, size_prior(obj, start), options, surface,
                np.random.default_rng([scene.seed, 2]))
        cameras = tuple(CameraRecord(view.view_id, view.T_w_c, view.intrinsics,
                                     store_image(png_bytes(view.rgb), ".png") if store_image else "") for view in views)
    if len(cloud.points) == 0:
        raise StageFailure("perception", "the object cloud is empty")
    # the check compares the object centre the later stages will use (the top outline's centroid)
    # with the true one: a raw point centroid is biased wherever cameras saw one side only
    try:
        desk = obj.family == PEDESTAL_FAMILY
        estimate = estimate_center_of_mass(cloud, scene.T_w_init,
                                           flat_top=scene.object.category in FLAT_TOP_CATEGORIES,
                                           depth_from_cloud=scene.object.category in BACK_HEAVY_CATEGORIES,
                                           desk_ranges=family_ranges(obj.family, obj.ranges) if desk else None)
    except StageFailure:
        raise StageFailure("perception", "no object top found in the cloud") from None
    if np.linalg.norm(estimate[:2] - scene.object.center_of_mass[:2]) > PERCEPTION_TOLERANCE_M:
        raise StageFailure("perception", "the perceived object centre is more than 10 cm off the object's")
    return Perception(cloud, estimate, report, cameras)


def propose_candidates(scene: Scene, cloud: PointCloud, options: GraspOptions, count: int,
                       cameras: tuple[CameraRecord, ...] = ()) -> list[Candidate]:
    """K numbered grasp candidates on the object, from the analytic rim sampler or from LoGNet."""
    if options.source == "lognet":
        # torch is imported only here: episodes with analytic candidates never pay its import time
        import torch

        from collabot.lognet.candidates import generate_lognet_candidates
        from collabot.lognet.runtime import load_checkpoint
        from collabot.lognet.shipped import episode_checkpoint

        model, _ = load_checkpoint(episode_checkpoint(options))
        threads = torch.get_num_threads()
        # one thread: episodes run two to a machine, and torch's threads on busy cores wait on each
        # other (a forward pass about 10x slower with 2 threads beside another process on 2 cores)
        torch.set_num_threads(options.lognet_threads)
        try:
            return generate_lognet_candidates(cloud, scene.T_w_init, model, ROBOTIQ_2F85, count,
                                              options.reference_spacing_m, options.crop_half_size_m,
                                              options.friction, np.random.default_rng([scene.seed, 3]),
                                              {camera.view_id: camera.T_w_c for camera in cameras})
        finally:
            torch.set_num_threads(threads)
    # the edge sampler works with the object upright: run it in the object frame (a tilted table's too)
    T_o_w = invert_transform(scene.T_w_init)
    return generate_edge_candidates(cloud.transformed(T_o_w), np.eye(4), ROBOTIQ_2F85,
                                    count, options.edge_spacing_m, options.finger_depth_m, options.friction,
                                    options.edges, [(T_o_w @ c.T_w_c, c.intrinsics) for c in cameras])


def number_candidates(scene: Scene, perception: Perception, candidates: list[Candidate],
                      store_image: BlobWriter) -> NumberedCandidates | None:
    """The K labels drawn on the image of the view the candidates belong to (s_i), stored as a PNG
    with each label's grasp pixel and label box; None when that view's image was not kept."""
    if not candidates:
        return None
    camera = next((c for c in perception.cameras if c.view_id == candidates[0].view_id and c.image_file), None)
    if camera is None:
        return None
    numbered = draw_numbered_candidates(read_png(Path(camera.image_file)), candidates, scene.T_w_init, camera.T_w_c,
                                        camera.intrinsics)
    return NumberedCandidates.of(numbered, store_image(png_bytes(numbered.image), ".png"))


def choose_grasps(scene: Scene, com_o: np.ndarray, candidates: list[Candidate], options: SelectionOptions,
                  numbered: NumberedCandidates | None = None, provider: ProviderConfig | None = None,
                  standoff_m: float | None = None) -> Selection:
    """N labels from the configured selector (with the perceived, not the simulator's, centre of mass),
    or from the VLM ``provider`` looking at the ``numbered`` image. With ``standoff_m`` (the robots'
    base stand-off) the geometric selector ranks first the sets whose bases stage 1 can park
    (``collabot.planning.placement``).

    Raises:
        StageFailure: ``local_grasp`` with fewer than N candidates; ``vlm_error`` when the VLM gave no
            valid answer after its retries, or has no image to look at.
        TransientFailure: ``vlm_error`` when the provider could not be asked (unreachable, timed out,
            key refused): this run's failure, not the episode's outcome, so it is asked again next run.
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
        tiers = placement_tiers(scene, candidates, standoff_m) if standoff_m is not None else None
        return select_grasps(options.selector, candidates, scene.num_robots, com_o, rng, options.friction,
                             FALLBACK_POOL, tiers, options.carry)
    if len(candidates) < scene.num_robots:
        raise StageFailure("local_grasp", f"{len(candidates)} collision-free candidates for {scene.num_robots} robots")
    if numbered is None:
        raise StageFailure("vlm_error", "no numbered image to show the VLM (it needs camera perception)")
    answer = ask_vlm(scene, len(candidates), Path(numbered.png_file).read_bytes(), provider, options.prompt_variant)
    if answer.provider_failed:
        raise TransientFailure("selection", "vlm_error", f"{provider.model}: {answer.error}")
    if answer.labels is None:
        raise StageFailure("vlm_error", f"{provider.model}: {answer.error}")
    # the reply as the answer keeps it: redacted and capped by the provider layer
    return Selection(labels=answer.labels, selector=f"vlm:{provider.model}", raw_response=answer.responses[-1],
                     parse_status=f"ok after {answer.attempts} attempt(s)", score=float("nan"))


def ask_vlm(scene: Scene, num_candidates: int, numbered_png: bytes, provider: ProviderConfig,
            variant: str) -> VLMSelection:
    """The VLM's labels for the scene's N robots among K numbered candidates (prompt ``variant``)."""
    prompt = grasp_selection_prompt(variant, scene.instruction, scene.object.category, scene.num_robots,
                                    num_candidates)
    return select_with_provider(provider_from_config(provider), prompt, numbered_png, scene.num_robots,
                                num_candidates)


@dataclass(frozen=True)
class GraspSet:
    """One grasp set the planner may try: its labels and refined grasps, or why it could not be
    refined (an alternative's refinement failing is the planner's business, not the stage's); a
    next-best set is refined only when the planner reaches it (``refined`` false until then)."""

    labels: tuple[int, ...]
    grasps: tuple[GraspPose, ...] = ()
    failure_category: str = ""
    failure_reason: str = ""

    @property
    def refined(self) -> bool:
        return bool(self.grasps or self.failure_category)


SetRefiner = Callable[[tuple[int, ...]], GraspSet]
"""Refines the grasp set of the given labels (``refined_set`` bound to one episode's inputs)."""


def refine_sets(scene: Scene, cloud: PointCloud, com_o: np.ndarray, candidates: list[Candidate],
                selection: Selection, options: GraspOptions, balance: bool = True) -> list[GraspSet]:
    """The ordered grasp sets for the planner: the selection's refined, then its next-best label
    sets, left for the planner to refine as it reaches them (most episodes plan the first).

    Raises:
        StageFailure: when the selection itself cannot be refined.
    """
    chosen = refine(scene, cloud, com_o, candidates, selection.labels, options, balance)
    return [GraspSet(selection.labels, tuple(chosen)), *(GraspSet(labels) for labels in selection.alternatives)]


def refined_set(scene: Scene, cloud: PointCloud, com_o: np.ndarray, candidates: list[Candidate],
                labels: tuple[int, ...], options: GraspOptions, balance: bool = True) -> GraspSet:
    """The grasp set of ``labels`` refined as ``refine`` does, or the reason it cannot be."""
    try:
        return GraspSet(labels, tuple(refine(scene, cloud, com_o, candidates, labels, options, balance)))
    except StageFailure as failure:
        return GraspSet(labels, failure_category=failure.category, failure_reason=failure.reason)


def refine(scene: Scene, cloud: PointCloud, com_o: np.ndarray, candidates: list[Candidate], labels: tuple[int, ...],
           options: GraspOptions, balance: bool = True) -> list[GraspPose]:
    """The labelled candidates' grasps, slid along their edges to balance the object (and, when
    the task turns it over, to put the grasp line over its centre of mass across the turn axis);
    with ``balance`` false, as chosen."""
    by_label = {c.label: c for c in candidates}
    grasps = [by_label[label].grasp for label in labels]
    if not balance:
        return grasps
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


def plan(scene: Scene, grasp_sets: list[GraspSet], robot: RobotSpecConfig, planning: PlanningOptions,
         sim: SimOptions, tries: int | None = None, refiner: SetRefiner | None = None) -> PlannedMotion:
    """Multi-robot IK, stage 1 and stage 2 on the simulated model, for the first of the
    ``grasp_sets`` that can be planned.

    A set with no IK solution, no approach (stage 1) or no carry (stage 2) passes to the next, at
    most ``tries`` sets in all (None: every set); a set holding every grasp an earlier failure
    depended on (its culprits) is skipped without counting. ``refiner`` refines the sets not
    refined yet as they are reached. The first set's failure is raised if none can be planned,
    saying how many were tried, and any other failure (an alternative that could not be refined,
    say) at once.
    """
    started = time.perf_counter()
    with scene_env(scene, robot, sim) as env:
        ctx = PlanningContext.from_env(env)
        return plan_first_feasible(ctx, scene, grasp_sets, robot, planning, time.perf_counter() - started,
                                   sim, tries or len(grasp_sets), refiner)


def plan_first_feasible(ctx: PlanningContext, scene: Scene, grasp_sets: list[GraspSet], robot: RobotSpecConfig,
                        planning: PlanningOptions, model_s: float, sim: SimOptions, tries: int,
                        refiner: SetRefiner | None, culprits: tuple[frozenset[int], ...] = ()) -> PlannedMotion:
    """``plan`` on the scene's model ``ctx``, whose checkout took ``model_s`` [s], skipping from the
    start the sets that hold all of one of ``culprits`` (label sets)."""
    first: StageFailure | None = None
    blamed = list(culprits)
    ik_s, tried, skipped = 0.0, 0, 0
    for grasp_set in grasp_sets:
        if tried == tries:
            break
        if any(labels <= set(grasp_set.labels) for labels in blamed):
            skipped += 1
            continue
        if not grasp_set.refined:
            if refiner is None:
                raise ValueError(f"grasp set {grasp_set.labels} is not refined and no refiner was given")
            grasp_set = refiner(grasp_set.labels)
        tried += 1
        started = time.perf_counter()
        try:
            if grasp_set.failure_category:
                raise StageFailure(grasp_set.failure_category, grasp_set.failure_reason)
            try:
                configs = solve_grasp_configurations(ctx, GraspIKRequest.for_scene(scene, grasp_set.grasps,
                                                                                   grasp_set.labels, robot, planning))
            finally:  # a set's IK counts whether it solved or not
                ik_s += time.perf_counter() - started
            motion_plan = plan_motion(ctx, scene, configs, planning, sim.grip_close_s, sim.settle_s)
        except StageFailure as failure:
            if failure.category not in PLANNING_FALLBACK:
                raise
            first = first or failure
            if failure.culprits:
                blamed.append(frozenset(failure.culprits))
            continue
        return PlannedMotion(tuple(configs), motion_plan, ik_s, model_s, grasp_set.labels, grasp_set.grasps, tried)
    if first is None:
        if skipped:  # a recovery's culprits (the slipping grasp) were in every set left
            raise StageFailure("local_grasp", f"each of the {skipped} grasp sets holds a grasp that failed")
        raise ValueError("the planner was given no grasp set")
    if tried > 1 or skipped:
        skips = f"; {skipped} skipped as they held a failure's grasps" if skipped else ""
        raise StageFailure(first.category, f"{first.reason} (and the {tried - 1} next-best grasp sets tried could "
                                           f"not be planned either{skips})", first.pose, attempts=tried)
    raise StageFailure(first.category, first.reason, first.pose, attempts=tried)


def simulate(scene: Scene, motion: PlannedMotion, robot: RobotSpecConfig, sim: SimOptions,
             video: Path | None = None,
             observer: Callable[[CollaborativeCarryEnv], ControlObserver] | None = None,
             perturbation: PerturbationOptions | None = None,
             compliance: ComplianceOptions | None = None, recovery: Recovery | None = None) -> RolloutRecord:
    """robosuite physics rollout of the plan, optionally recording a video.

    ``observer`` builds the rollout's ``on_control`` observer for the new environment (a
    demonstration recorder: ``collabot.baselines.demonstrations``); ``perturbation`` changes the
    simulated object from the one the plan was made for; ``compliance`` switches on the compliant
    closed-chain layer; ``recovery`` watches the carry and recovers from incipient slip
    (``collabot.pipeline.recovery``).
    """
    perturbed = perturbation is not None and not perturbation.nominal
    with scene_env(scene, robot, sim, keep=not perturbed) as env:
        if perturbed:
            perturb_object(env, perturbation)
        on_control = observer(env) if observer is not None else None
        if video is None:
            return _carry(env, scene, motion, recovery, lambda trajectory, watch: rollout(
                env, trajectory, on_control=on_control, compliance=compliance, watch=watch))
        from collabot.sim.video import VideoRecorder

        with VideoRecorder(env, video) as recorder:
            return _carry(env, scene, motion, recovery, lambda trajectory, watch: rollout(
                env, trajectory, on_frame=recorder.capture, frame_every_s=1.0 / recorder.fps, on_control=on_control,
                compliance=compliance, watch=watch))


def _carry(env: CollaborativeCarryEnv, scene: Scene, motion: PlannedMotion, recovery: Recovery | None,
           run: Run) -> RolloutRecord:
    """The plan's rollout through ``run``, with slip recovery when ``recovery`` is given and enabled
    and the carry is level (an object turned over mid-air cannot be set down where it is)."""
    if recovery is None or not recovery.options.enabled or not is_level_carry(scene):
        return run(motion.plan.trajectory, None)
    return carry_with_recovery(env, scene, motion, recovery, run)


def recovery_for(grasp_sets: list[GraspSet], refiner: SetRefiner | None, robot: RobotSpecConfig,
                 planning: PlanningOptions, sim: SimOptions, options: RecoveryOptions, tries: int) -> Recovery:
    """The recovery of an episode whose planner had ``grasp_sets``: it plans again with the same
    fallback (at most ``tries`` sets), from the joints and object pose where the carry stopped."""

    def replan(ctx: PlanningContext, here: Scene, slipped: tuple[frozenset[int], ...]) -> PlannedMotion:
        return plan_first_feasible(ctx, here, grasp_sets, robot, planning, 0.0, sim, tries, refiner, slipped)

    return Recovery(options, replan, planning, sim)


