"""Typed configuration: experiments, tasks, robots and stage options.

Every model forbids unknown keys, so a typo in a YAML file is an error that names the field
instead of a silently ignored setting. ``load_experiment`` resolves the task files an experiment
refers to, applies ``--set`` overrides and reports every problem as a ``ConfigError`` naming
the file and the dotted field path.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal

from pydantic import Discriminator, Field, Tag, model_validator

from collabot.baselines.diffusion_policy.configuration import DiffusionPolicyConfig, PolicySection
from collabot.errors import ConfigError
from collabot.lognet_config import LoGNetConfig, ModelSection
from collabot.options import (
    NonNegativeFloat,
    PositiveFloat,
    Range,
    StrictModel,
    apply_override,
    parse_override,
    read_yaml,
    validate,
)


class TableFamily(StrictModel):
    """Parameter ranges of a rectangular four-leg table (PROTOCOL.md, task Tbl)."""

    family: Literal["table"] = "table"
    top_length_m: Range = Range(low=1.1, high=1.3)
    top_width_m: Range = Range(low=0.7, high=0.9)
    top_thickness_m: Range = Range(low=0.025, high=0.035)
    height_m: Range = Range(low=0.72, high=0.78)
    leg_width_m: Range = Range(low=0.04, high=0.05)
    leg_inset_m: Range = Range(low=0.04, high=0.08)
    mass_kg: Range = Range(low=6.0, high=10.0)
    friction: PositiveFloat = 0.8


class LibraryObject(StrictModel):
    """An object of any procedural family of the library (``collabot.objects.FAMILIES``: chair,
    bench, desk, ...), each parameter uniform in its range; ``ranges`` overrides some of them
    (a fixed value is ``[v, v]``; mass follows from ``density_kg_m3``)."""

    family: str
    ranges: dict[str, tuple[float, float]] = Field(default_factory=dict)


def _object_kind(value: object) -> str:
    """``table`` (the episode table with an explicit mass range) or any other library family."""
    family = value.get("family", "table") if isinstance(value, dict) else getattr(value, "family", "table")
    return "table" if family == "table" else "library"


ObjectSpec = Annotated[
    Annotated[TableFamily, Tag("table")] | Annotated[LibraryObject, Tag("library")], Discriminator(_object_kind)
]


class StartPose(StrictModel):
    """Where and how the object rests at p_init.

    ``tilt_deg`` > 0 tips it over the foot line on its −y side (object frame) until the top's edge
    rests on a support block, as the Tilted TABLE scene (PROTOCOL.md: two legs on the floor, the
    top's edge on a block, 20–35°); the block is placed under the lowest point beyond that line.
    """

    position_m: tuple[float, float] = (0.0, 0.0)  # p_init on the floor; the room spans ±4 m
    tilt_deg: Range = Range(low=0.0, high=0.0)
    support_block_m: tuple[PositiveFloat, PositiveFloat] = (0.3, 0.2)  # block footprint (x, y)

    @model_validator(mode="after")
    def _tilt_range(self) -> StartPose:
        if self.tilt_deg.low < 0 or self.tilt_deg.high >= 80:
            raise ValueError("tilt_deg must lie in [0, 80)")
        return self


class PathObstacle(StrictModel):
    """A fixed box placed relative to the straight path p_init → p_end (its direction is drawn per
    episode): ``along`` 0 at p_init, 1 at p_end; ``lateral_m`` to the left of the path; on the floor."""

    along: float = 0.5
    lateral_m: float = 0.0
    half_size_m: tuple[PositiveFloat, PositiveFloat, PositiveFloat] = (0.2, 0.2, 0.4)


class RobotSpecConfig(StrictModel):
    """The mobile manipulator model used for every robot of a task."""

    # A 6-DoF arm on a holonomic base, 9 DoF like the paper's Mecanum base + JAKA Zu 7. The UR5e's
    # 28 N·m wrist carries a table edge; the Panda's 12 N·m wrist cannot (measured: it sags 0.2 rad).
    arm: Literal["UR5e"] = "UR5e"
    base: Literal["OmronMobileBase"] = "OmronMobileBase"
    gripper: Literal["Robotiq85Gripper"] = "Robotiq85Gripper"
    base_standoff_m: PositiveFloat = 0.6  # horizontal grasp-point-to-base distance the IK starts from
    # the lift column is held low: a lower shoulder reaches a table edge with less gravity torque
    torso_height_m: Annotated[float, Field(ge=0.0, le=0.34)] = 0.0
    # planned static torque (arm weight + payload share) must stay below this fraction of each limit
    max_torque_fraction: Annotated[float, Field(gt=0.0, le=1.0)] = 0.8


class Motion(StrictModel):
    """The object's motion from p_init to p_end: lift, planar move with yaw, put down.

    Each of lift, distance and turn is a number or a range drawn per episode (PROTOCOL.md's Tbl:
    lift 5–10 cm, 1.0–1.5 m, 15–45°). ``flip_deg`` turns the object about its own x axis as well
    (Flip Chr: 90°, a chair laid on its back); the goal then rests on the floor where the object's
    floor outline was centred.
    """

    lift_m: Range = Range(low=0.10, high=0.10)
    translate_m: Range = Range(low=1.0, high=1.0)
    direction_deg: Range = Range(low=0.0, high=360.0)
    yaw_deg: Range = Range(low=30.0, high=30.0)
    flip_deg: Annotated[float, Field(ge=-180.0, le=180.0)] = 0.0

    @model_validator(mode="after")
    def _non_negative(self) -> Motion:
        for name in ("lift_m", "translate_m"):
            if getattr(self, name).low < 0:
                raise ValueError(f"{name} must not be negative")
        return self


class TableFixture(StrictModel):
    """A static table the goal is defined against (PROTOCOL.md, Align): the object's goal is beside
    the table's long side, its front (+y) facing the table, ``clearance_m`` from the table's edge."""

    top_length_m: Range = Range(low=1.2, high=1.4)
    top_width_m: Range = Range(low=0.7, high=0.8)
    height_m: Range = Range(low=0.72, high=0.76)
    leg_width_m: PositiveFloat = 0.05
    clearance_m: Range = Range(low=0.10, high=0.20)


class Placement(StrictModel):
    """Seeded random initial base poses (PROTOCOL.md, 'Robots')."""

    radius_m: Range = Range(low=1.5, high=3.0)
    min_base_separation_m: PositiveFloat = 0.8


class TaskConfig(StrictModel):
    """A task T = [O, p_init, p_end] with its robots: one file under configs/tasks/."""

    name: str
    instruction: str
    num_robots: Annotated[int, Field(ge=1, le=6)] = 2
    num_candidates: Annotated[int, Field(ge=1)] = 10
    object: ObjectSpec = TableFamily()
    start: StartPose = StartPose()
    obstacles: list[PathObstacle] = Field(default_factory=list)
    fixture: TableFixture | None = None
    # the goal's angle tolerance when the task needs its own (PROTOCOL.md: Flip Chr 15°)
    angle_tolerance_deg: PositiveFloat | None = None
    robot: RobotSpecConfig = RobotSpecConfig()
    motion: Motion = Motion()
    placement: Placement = Placement()

    @model_validator(mode="after")
    def _enough_candidates(self) -> TaskConfig:
        if self.num_candidates < self.num_robots:
            raise ValueError(f"num_candidates ({self.num_candidates}) must be >= num_robots ({self.num_robots})")
        yaw = self.motion.yaw_deg
        if self.fixture is not None and (yaw.low != yaw.high or yaw.low % 90 != 0):
            raise ValueError("a fixture stands square to the room: motion.yaw_deg must be one multiple of 90")
        return self


class PerceptionOptions(StrictModel):
    """How the object point cloud is obtained.

    ``cameras``: RGB-D from every robot's mast camera, segmented by ``segmenter`` and fused.
    ``mesh``: surface samples of the true object (a labelled shortcut for isolating later stages).
    """

    source: Literal["cameras", "mesh"] = "cameras"
    segmenter: Literal["geometric", "oracle", "clipseg"] = "geometric"
    # clipseg: a local CLIPSeg save_pretrained folder (collabot/perception/open_vocab.py)
    open_vocab_checkpoint: str = ""
    open_vocab_threshold: Annotated[float, Field(gt=0, lt=1)] = 0.5
    image_width: Annotated[int, Field(ge=32)] = 320
    image_height: Annotated[int, Field(ge=32)] = 240
    fovy_deg: Annotated[float, Field(gt=10, lt=150)] = 60.0  # vertical field of view of the mast cameras
    camera_height_m: Annotated[float, Field(gt=0.2, lt=2.5)] = 1.6  # mast camera mount above the floor
    # simulator: camera poses as the robots know them; colmap: estimated from the images (robot 0's
    # pose known, a sweep of frames between the robots, pycolmap features + PnP on depth), for real data
    camera_poses: Literal["simulator", "colmap"] = "simulator"
    num_points: Annotated[int, Field(ge=100)] = 6000  # mesh source only
    noise_std_m: NonNegativeFloat = 0.002  # mesh source only


class GraspOptions(StrictModel):
    """Where grasp candidates come from, and their balance refinement.

    ``source: analytic`` is the rim sampler of the first episode (no learning, the baseline);
    ``lognet`` predicts local grasps with the LoGNet checkpoint at ``checkpoint``.
    """

    source: Literal["analytic", "lognet"] = "analytic"
    checkpoint: str = ""  # a LoGNet best.pt, e.g. .state/models/small/local/best.pt
    reference_spacing_m: PositiveFloat = 0.1  # P_obj thinned to one LoGNet reference point per voxel
    crop_half_size_m: PositiveFloat = 0.1  # r of the crops (the training dataset's)
    edge_spacing_m: PositiveFloat = 0.05
    finger_depth_m: PositiveFloat = 0.015  # how far the fingertips reach in from the edge
    friction: PositiveFloat = 0.5  # μ for the friction-cone check

    @model_validator(mode="after")
    def _checkpoint_given(self) -> GraspOptions:
        if self.source == "lognet" and not self.checkpoint:
            raise ValueError("source lognet needs checkpoint: the path of a LoGNet best.pt")
        return self


PromptVariant = Literal["w/o ABC", "w/o BC", "w/o B", "w/o C", "full"]


class SelectionOptions(StrictModel):
    """Which selector chooses N of the K numbered candidates.

    With ``provider`` (a ``configs/vlm/*.yaml`` file) a VLM chooses from the numbered image with the
    ``prompt_variant`` prompt, and ``selector`` is not used; no valid answer after the retries ends
    the episode as ``vlm_error``.
    """

    selector: Literal["geometric", "random", "optimal"] = "geometric"
    provider: str = ""
    prompt_variant: PromptVariant = "full"
    friction: PositiveFloat = 0.5  # μ of the contact-force problem (the optimal selector)


class PlanningOptions(StrictModel):
    """IK restarts, approach and carry speeds, the stage-2 object path and the carry's timing.

    ``object_path: ompl`` plans the level carry around the scene's boxes (RRT* in x, y, yaw; the
    floor outline of the object and of the robots' bases in their grasp places, grown by
    ``object_clearance_m``); ``straight`` is the direct line. ``timing: toppra`` times the carry on
    one shared path parameter under every robot's joint velocity and acceleration limits;
    ``min_jerk`` is the fixed min-jerk profile.
    """

    # A* on a floor grid is faster than RRT* and never longer on these scenes (benchmarks/stage1.py)
    stage1_base: Literal["astar", "ompl"] = "astar"
    stage1_budget_s: PositiveFloat = 1.0  # OMPL's time cap per stage-1 query (base route, arm move)
    object_path: Literal["ompl", "straight"] = "ompl"
    object_clearance_m: NonNegativeFloat = 0.15
    stage2_budget_s: PositiveFloat = 3.0  # OMPL's time cap per object-path query
    stage2_iterations: Annotated[int, Field(ge=1)] = 2000  # RRT* iterations (the deterministic stop)
    stage2_replans: Annotated[int, Field(ge=0)] = 3  # replans around poses a robot cannot follow
    # ik: per-waypoint IK of every grip site; neo: the closed-chain reactive QP (joint-limit and
    # collision dampers, manipulability, cheaper base motion) integrated along the object path
    follower: Literal["ik", "neo"] = "ik"
    timing: Literal["toppra", "min_jerk"] = "toppra"
    # carry accelerations as a share of the joints' limits (a grasp slips before a motor saturates)
    carry_acceleration_scale: Annotated[float, Field(gt=0, le=1)] = 0.25
    ik_restarts: Annotated[int, Field(ge=1)] = 12
    pregrasp_offset_m: PositiveFloat = 0.10
    object_speed_mps: PositiveFloat = 0.12
    object_yaw_rate_dps: PositiveFloat = 8.0
    lift_speed_mps: PositiveFloat = 0.04
    waypoint_step_m: PositiveFloat = 0.02


class SimOptions(StrictModel):
    """Physics and the grasp/settle timing of the rollout."""

    timestep_s: PositiveFloat = 0.002
    noslip_iterations: Annotated[int, Field(ge=0)] = 10
    grip_close_s: PositiveFloat = 1.5
    settle_s: PositiveFloat = 1.0


class SuccessOptions(StrictModel):
    """Tolerances of the success checks (PROTOCOL.md); they only affect the judgement, not the rollout."""

    position_tolerance_m: PositiveFloat = 0.05
    angle_tolerance_deg: PositiveFloat = 10.0
    slip_limit_m: PositiveFloat = 0.03


class StageOptions(StrictModel):
    """Options of every pipeline stage; each stage's cache key includes only its own part."""

    perception: PerceptionOptions = PerceptionOptions()
    grasping: GraspOptions = GraspOptions()
    selection: SelectionOptions = SelectionOptions()
    planning: PlanningOptions = PlanningOptions()
    sim: SimOptions = SimOptions()
    success: SuccessOptions = SuccessOptions()


class TaskEntry(StrictModel):
    """One task of an experiment and how many episodes to run on it.

    ``instances``: how many object instances the episodes share (PROTOCOL.md: 10 episodes =
    5 instances × 2 robot placements; episode k uses instance k mod instances); unset, every
    episode draws its own instance.
    """

    task: TaskConfig
    episodes: Annotated[int, Field(ge=1)] = 10
    instances: Annotated[int, Field(ge=1)] | None = None


class RunnerOptions(StrictModel):
    """Where a flow's task runs execute (``flows/runners.py``); results do not depend on it.

    ``sequential`` runs one episode after another in the flow's process (physics and planning
    share few cores); ``threads`` and ``processes`` run ``workers`` episodes at once on this
    machine; ``dask`` sends them to the dask.distributed scheduler at ``address`` (e.g.
    ``tcp://host:8786``) or, with no address, to a ``LocalCluster`` of ``workers`` processes
    started for the run; ``ray`` to the Ray cluster at ``address`` (``ray://host:10001``, ``auto``).

    Every worker must see the same artifact store (``COLLABOT_ARTIFACTS``) and Prefect result
    storage: a worker that cannot read an upstream stage's file cannot run the next stage.
    ``result_storage`` names one folder on storage that every worker mounts (a path or a
    ``file://`` URL); the run then keeps its artifacts in ``<folder>/artifacts`` and Prefect's
    results in ``<folder>/results``, and sets ``COLLABOT_ARTIFACTS`` for the flow and for every
    worker. Left empty, the flow's own store is passed to the workers as an absolute path, which
    is enough on one machine (a LocalCluster) or where that path is a shared mount. The flow's
    Prefect settings go to the workers with each task, ``PREFECT_API_URL`` included: without one
    (the embedded default) each worker process starts a temporary server of its own, which on a
    remote cluster keeps its task runs in that worker's ``PREFECT_HOME``.
    """

    kind: Literal["sequential", "threads", "processes", "dask", "ray"] = "sequential"
    workers: Annotated[int, Field(ge=1)] | None = None  # threads, processes, dask LocalCluster
    address: str = ""
    result_storage: str = ""

    @model_validator(mode="after")
    def _consistent(self) -> RunnerOptions:
        if self.address and self.kind not in ("dask", "ray"):
            raise ValueError(f"address is for kind dask or ray, not {self.kind}")
        if self.kind == "ray" and not self.address:
            raise ValueError("kind ray needs address: a Ray cluster such as ray://host:10001 or auto")
        if self.workers is not None and (self.kind in ("sequential", "ray") or self.address):
            raise ValueError("workers sizes a local pool (threads, processes, dask without address); "
                             "a running cluster has its own")
        scheme, sep, _ = self.result_storage.partition("://")
        if sep and scheme != "file":
            raise ValueError(f"result_storage {scheme}:// is not supported: the artifact store is a folder, "
                             "give a path or file:// URL on storage every worker mounts")
        return self

    @property
    def storage_path(self) -> Path | None:
        """The shared folder of ``result_storage`` as an absolute path (None when not set)."""
        if not self.result_storage:
            return None
        return Path(self.result_storage.removeprefix("file://")).expanduser().resolve()


class ExperimentConfig(StrictModel):
    """Root config of a `collabot run`: tasks, episode counts, seed, stage options, report folder."""

    name: str
    seed: Annotated[int, Field(ge=0)] = 0
    tasks: list[TaskEntry]
    stages: StageOptions = StageOptions()
    runner: RunnerOptions = RunnerOptions()
    report_dir: str = Field(default="", description="defaults to reports/<name>")
    # ``table3``: the success and failure tables in the paper's layout, beside its numbers
    layout: Literal["tasks", "table3"] = "tasks"
    videos: Annotated[int, Field(ge=0)] = 0  # the first this many episodes of each task get a video and image sheet

    @property
    def report_path(self) -> Path:
        return Path(self.report_dir or f"reports/{self.name}")


class SceneEntry(StrictModel):
    """One fixed scene of a grasp-selection table: a task at one seed (a fixed instance and placement)."""

    label: str  # the row name in the table, e.g. "TABLE-2"
    task: TaskConfig
    seed: Annotated[int, Field(ge=0)] = 0


class GraspSelectionConfig(StrictModel):
    """Root config of a grasp-selection table (``kind: grasp_selection``; the paper's Table I).

    Every scene goes through perception and candidate generation once; every selector (model-free
    names, and VLM provider config files under ``providers``) chooses N of its K candidates, and the
    chosen set's ω, MSV and f_max are computed with the object's true mass and centre of mass.
    """

    kind: Literal["grasp_selection"] = "grasp_selection"
    name: str
    scenes: list[SceneEntry]
    selectors: list[Literal["geometric", "random", "optimal"]] = ["geometric", "optimal", "random"]
    providers: list[str] = Field(default_factory=list)  # configs/vlm/*.yaml
    prompt_variant: str = "full"
    stages: StageOptions = StageOptions()
    report_dir: str = Field(default="", description="defaults to reports/<name>")

    @property
    def report_path(self) -> Path:
        return Path(self.report_dir or f"reports/{self.name}")


class PromptAblationConfig(StrictModel):
    """Root config of the prompt ablation (``kind: prompt_ablation``; the paper's Table II).

    The same table seen from different robot cameras (``views``: one scene entry per placement);
    each provider answers with every prompt ``variant``. A selection succeeds when its f_max
    problem is feasible and the grasp set is IK-feasible. With no provider the model-free
    ``selectors`` run instead (prompt variants do not apply to them), and the table says so.
    """

    kind: Literal["prompt_ablation"] = "prompt_ablation"
    name: str
    views: list[SceneEntry]
    variants: list[PromptVariant] = ["w/o ABC", "w/o BC", "w/o B", "w/o C", "full"]
    providers: list[str] = Field(default_factory=list)  # configs/vlm/*.yaml
    selectors: list[Literal["geometric", "random", "optimal"]] = ["geometric", "optimal", "random"]
    stages: StageOptions = StageOptions()
    report_dir: str = Field(default="", description="defaults to reports/<name>")

    @property
    def report_path(self) -> Path:
        return Path(self.report_dir or f"reports/{self.name}")


class FamilyEntry(StrictModel):
    """How many objects of one procedural family, and any parameter ranges that differ from its defaults."""

    count: Annotated[int, Field(ge=0)] = 1
    ranges: dict[str, tuple[float, float]] = Field(default_factory=dict)


class ShapeNetSource(StrictModel):
    """Meshes a user has on disk (ShapeNetCore / ShapeNetSem / a flat folder), DA²-normalised."""

    root: str
    limit: Annotated[int, Field(ge=1)] | None = None


class ObjectSources(StrictModel):
    """Where the dataset's objects come from: procedural families and optionally local meshes."""

    families: dict[str, FamilyEntry] = Field(default_factory=dict)
    shapenet: ShapeNetSource | None = None


class AnnotationOptions(StrictModel):
    """Antipodal two-finger grasp annotation on an object's mesh (Robotiq 2F-85)."""

    friction: PositiveFloat = 0.5  # μ of the friction-cone check
    surface_samples: Annotated[int, Field(ge=10)] = 3000  # first contacts drawn on the surface
    cone_fraction: Annotated[float, Field(gt=0, le=1)] = 0.8  # ray directions within this share of the cone
    approach_angles: Annotated[int, Field(ge=1)] = 12  # approach directions tried about the closing axis
    min_width_m: PositiveFloat = 0.004
    width_margin_m: NonNegativeFloat = 0.005  # widths up to stroke − margin
    collision_spacing_m: PositiveFloat = 0.005  # spacing of the surface points the gripper is checked against
    max_grasps: Annotated[int, Field(ge=1)] = 200  # 10 views × 12 samples draw from these
    pairs: Annotated[int, Field(ge=0)] = 64  # dual grasps scored per object
    min_pair_distance_m: NonNegativeFloat = 0.3
    default_mass_kg: PositiveFloat = 10.0  # for meshes without a known mass (weight scales f_max only)


class SampleOptions(StrictModel):
    """Local samples, paper Eq. (3): a virtual RGB-D view per random rotation and crops around grasps."""

    views_per_object: Annotated[int, Field(ge=1)] = 10
    samples_per_view: Annotated[int, Field(ge=1)] = 12
    image_width: Annotated[int, Field(ge=16)] = 640
    image_height: Annotated[int, Field(ge=16)] = 480
    fovy_deg: Annotated[float, Field(gt=10, lt=150)] = 60.0
    depth_noise_m: NonNegativeFloat = 0.0
    crop_half_size_m: PositiveFloat = 0.1  # r of Eq. (3): the crop is the cube ‖x − p‖∞ < r
    # "whole": the entire view, centred on p, as a tabletop network would see a large object (baseline)
    crop_mode: Literal["local", "whole"] = "local"
    reference_offset_m: NonNegativeFloat = 0.02  # p = contact + U(−δ, δ)³
    visibility_distance_m: PositiveFloat = 0.01  # a contact is seen when a view point lies this close
    min_visible_contacts: Annotated[int, Field(ge=1, le=2)] = 1
    num_points: Annotated[int, Field(ge=16)] = 2048
    min_crop_points: Annotated[int, Field(ge=1)] = 64


class DatasetConfig(StrictModel):
    """Root config of a dataset run (``kind: dataset``): objects, annotation, samples, storage."""

    kind: Literal["dataset"] = "dataset"
    name: str
    seed: Annotated[int, Field(ge=0)] = 0
    objects: ObjectSources
    annotation: AnnotationOptions = AnnotationOptions()
    samples: SampleOptions = SampleOptions()
    train_fraction: Annotated[float, Field(gt=0, lt=1)] = 0.7
    shard_size: Annotated[int, Field(ge=1)] = 4096
    output_dir: str = Field(default="", description="defaults to datasets/<name>")
    task_runner: Literal["threads", "processes"] = "threads"  # processes sidestep the GIL for CPU-bound work
    max_workers: Annotated[int, Field(ge=1)] = 2

    @property
    def output_path(self) -> Path:
        return Path(self.output_dir or f"datasets/{self.name}")


class TrainingConfig(StrictModel):
    """Root config of a LoGNet training run (``kind: training``).

    ``dataset`` names a dataset config (``configs/datasets/*.yaml``, built first through its cached
    flow) or an existing dataset folder. With ``whole_view_baseline`` the same network is also
    trained on the whole-view variant of that dataset (the scale-mismatch baseline of the eval).
    """

    kind: Literal["training"] = "training"
    name: str
    dataset: str
    seed: Annotated[int, Field(ge=0)] = 0
    epochs: Annotated[int, Field(ge=1)] = 20
    batch_size: Annotated[int, Field(ge=1)] = 32
    learning_rate: PositiveFloat = 1e-3
    weight_decay: NonNegativeFloat = 0.0
    schedule: Literal["cosine", "constant"] = "cosine"
    loss_weights: tuple[PositiveFloat, PositiveFloat, PositiveFloat] = (1.0, 1.0, 1.0)  # λ1 (v), λ2 (t), λ3 (α)
    device: Literal["auto", "cpu", "cuda"] = "auto"
    threads: Annotated[int, Field(ge=1)] | None = None  # torch CPU threads (default: torch's choice)
    model: ModelSection = LoGNetConfig()
    whole_view_baseline: bool = True
    output_dir: str = Field(default="", description="defaults to .state/models/<name>")
    report_dir: str = Field(default="", description="defaults to reports/lognet")

    @property
    def output_path(self) -> Path:
        return Path(self.output_dir or f".state/models/{self.name}")

    @property
    def report_path(self) -> Path:
        return Path(self.report_dir or "reports/lognet")


MicroBenchmark = Literal["grasp_metrics", "object_path", "toppra", "rollout"]  # collabot.benchmarking


class NightlyThresholds(StrictModel):
    """How much worse than the previous nightly run a figure must be to count as a regression.

    ``min_time_increase_s`` keeps millisecond stages (scene, selection) from flagging on clock
    noise: a time must also have grown by this many seconds. Real-time factors (higher is better)
    use ``time_increase`` on the time they stand for: a drop from 5× to 4× is a 25% increase.
    """

    success_drop: Annotated[float, Field(ge=0, le=1)] = 0.1  # absolute drop of a success rate
    time_increase: PositiveFloat = 0.25  # relative increase of a time
    min_time_increase_s: NonNegativeFloat = 0.05


class NightlyConfig(StrictModel):
    """Root config of the nightly benchmark (``kind: nightly``): a fixed episode suite and
    micro-benchmarks, compared with the previous nightly run of the same ``name``.

    In the YAML, ``experiment`` is an experiment file (relative to this file or the working
    directory) or an inline experiment mapping, and ``experiment_overrides`` (``key=value``, as
    ``collabot run --set``) shrink it to the nightly suite; both are resolved when the file is
    loaded. Run folders ``<history_dir>/<timestamp>/`` keep each night's figures; ``report_dir``
    (default: ``history_dir``) holds the latest comparison and ``latest.json``.
    """

    kind: Literal["nightly"] = "nightly"
    name: str
    experiment: ExperimentConfig
    micro: list[MicroBenchmark] = ["grasp_metrics", "object_path", "toppra", "rollout"]
    repeats: Annotated[int, Field(ge=1)] = 5  # timed calls per micro-benchmark (the median is the figure)
    thresholds: NightlyThresholds = NightlyThresholds()
    history_dir: str = "reports/nightly"
    report_dir: str = Field(default="", description="defaults to history_dir")

    @property
    def history_path(self) -> Path:
        return Path(self.history_dir)

    @property
    def report_path(self) -> Path:
        return Path(self.report_dir or self.history_dir)


class DemonstrationOptions(StrictModel):
    """How many expert demonstrations to record per task, and how many expert episodes to try for them."""

    demos_per_task: Annotated[int, Field(ge=1)] = 50
    max_attempts_per_task: Annotated[int, Field(ge=1)] = 150
    control_hz: PositiveFloat = 10.0


class DiffusionTrainingOptions(StrictModel):
    """Optimiser settings of one policy's training (``collabot.baselines.diffusion_policy.train``)."""

    epochs: Annotated[int, Field(ge=1)] = 100
    batch_size: Annotated[int, Field(ge=1)] = 256
    lr: PositiveFloat = 1e-4
    weight_decay: NonNegativeFloat = 1e-6
    warmup_steps: Annotated[int, Field(ge=0)] = 500
    ema_decay: Annotated[float, Field(ge=0, lt=1)] = 0.9999
    seed: Annotated[int, Field(ge=0)] = 0
    device: Literal["auto", "cpu", "cuda"] = "auto"
    # CPU threads of one training (0: torch's default); with several policies training side by
    # side on a runner's workers, 1 each uses the cores without oversubscribing them
    threads: Annotated[int, Field(ge=0)] = 0


class PolicyEvaluationOptions(StrictModel):
    """Closed-loop evaluation: the experiment's episodes (same seeds, scenes and checks as CollaBot's),
    each given ``time_limit_factor`` × the task's longest demonstration."""

    time_limit_factor: Annotated[float, Field(ge=1)] = 1.25


class DiffusionBaselineConfig(StrictModel):
    """Root config of the Diffusion Policy baseline (``kind: dp_baseline``).

    ``experiment`` (a file relative to this one, or a mapping, shrunk by ``experiment_overrides``
    as for the nightly benchmark) is CollaBot's Table III run: its pipeline is the expert, its
    tasks are the ones demonstrated and its episodes the ones evaluated. One policy is trained per
    task, as the paper does.
    """

    kind: Literal["dp_baseline"] = "dp_baseline"
    name: str
    experiment: ExperimentConfig
    demonstrations: DemonstrationOptions = DemonstrationOptions()
    policy: PolicySection = DiffusionPolicyConfig()
    training: DiffusionTrainingOptions = DiffusionTrainingOptions()
    evaluation: PolicyEvaluationOptions = PolicyEvaluationOptions()
    runner: RunnerOptions = RunnerOptions()
    # CollaBot's episodes.csv of the same experiment (a Table III run), shown beside the baseline
    collabot_episodes: str = ""
    report_dir: str = Field(default="", description="defaults to reports/<name>")

    @property
    def report_path(self) -> Path:
        return Path(self.report_dir or f"reports/{self.name}")


PAPER_SECTIONS = {"table1": "grasp_selection", "table2": "prompt_ablation", "table3": "experiment",
                  "lognet": "training"}


class PaperConfig(StrictModel):
    """Root config of the paper's tables (``kind: paper``): Table I, Table II, Table III with its
    failure analysis and component timings, and the LoGNet comparison, in one report folder.

    In the YAML each section is a config file (relative to this file or the working directory) or
    ``{file: ..., overrides: [key=value, ...]}``, which shrinks it (fewer episodes, a smaller
    training) the way ``collabot run --set`` would; both are resolved when the file is loaded.
    Each section's own report goes to ``<report_dir>/<section>/`` (``report_dir`` defaults to
    ``reports/<name>``); the combined tables, plots and provenance sit at the top of the folder.
    """

    kind: Literal["paper"] = "paper"
    name: str
    table1: GraspSelectionConfig
    table2: PromptAblationConfig
    table3: ExperimentConfig
    lognet: TrainingConfig
    # the Diffusion Policy baseline, evaluated on table3's episodes: its row joins Table III
    dp_baseline: DiffusionBaselineConfig | None = None
    report_dir: str = Field(default="", description="defaults to reports/<name>")

    @model_validator(mode="after")
    def _baseline_on_table3(self) -> PaperConfig:
        if self.dp_baseline is not None:
            theirs, ours = self.dp_baseline.experiment, self.table3
            same_tasks = [t.model_dump() for t in theirs.tasks] == [t.model_dump() for t in ours.tasks]
            if theirs.seed != ours.seed or not same_tasks:
                raise ValueError("dp_baseline.experiment must run table3's episodes (the same seed and tasks)")
        return self

    @property
    def report_path(self) -> Path:
        return Path(self.report_dir or f"reports/{self.name}")


def load_task(path: Path) -> TaskConfig:
    """Load and validate one task file."""
    return validate(TaskConfig, read_yaml(path), str(path))  # type: ignore[return-value]


def load_experiment(path: Path, overrides: list[str] | tuple[str, ...] = ()) -> ExperimentConfig:
    """Load an experiment YAML, inline its task files, apply overrides and validate.

    Task entries may give ``task: path/to/task.yaml`` (relative to the experiment file's folder
    or to the working directory) or an inline mapping.
    """
    data = read_yaml(path)
    _inline_tasks(data, "tasks", path)
    for text in overrides:
        keys, value = parse_override(text)
        apply_override(data, keys, value)
    return validate(ExperimentConfig, data, str(path))  # type: ignore[return-value]


def _inline_tasks(data: dict, key: str, path: Path) -> None:
    """Replace every ``task: file.yaml`` of the list ``data[key]`` with the file's validated content."""
    entries = data.get(key)
    if isinstance(entries, list):
        for entry in entries:
            if isinstance(entry, dict) and isinstance(entry.get("task"), str):
                task_file = _resolve(entry["task"], path.parent)
                entry["task"] = read_yaml(task_file)
                validate(TaskConfig, entry["task"], str(task_file))  # errors name the task file


RunConfig = (ExperimentConfig | DatasetConfig | TrainingConfig | GraspSelectionConfig | PromptAblationConfig
             | NightlyConfig | PaperConfig | DiffusionBaselineConfig)


def load_run_config(path: Path, overrides: list[str] | tuple[str, ...] = ()) -> RunConfig:
    """Load what ``collabot run`` was given: by its ``kind`` a dataset, a training, a grasp-selection,
    a prompt-ablation, a nightly, a paper-tables, a Diffusion Policy baseline or an experiment config."""
    data = read_yaml(path)
    if data.get("kind") == "nightly":
        return _with_experiment(data, path, overrides)
    if data.get("kind") == "dp_baseline":
        return _with_experiment(data, path, overrides, DiffusionBaselineConfig)
    if data.get("kind") == "paper":
        return _paper(data, path, overrides)
    kinds = {"dataset": DatasetConfig, "training": TrainingConfig, "grasp_selection": GraspSelectionConfig,
             "prompt_ablation": PromptAblationConfig}
    if data.get("kind") in kinds:
        _inline_tasks(data, "scenes", path)
        _inline_tasks(data, "views", path)
        if isinstance(data.get("providers"), list):  # provider files, like task files, relative to this one
            data["providers"] = [str(_resolve(p, path.parent)) if isinstance(p, str) else p
                                 for p in data["providers"]]
        for text in overrides:
            keys, value = parse_override(text)
            apply_override(data, keys, value)
        return validate(kinds[data["kind"]], data, str(path))  # type: ignore[return-value]
    return load_experiment(path, overrides)


def _resolve(reference: str, folder: Path) -> Path:
    candidate = folder / reference
    return candidate if candidate.exists() else Path(reference)


def load_nightly(path: Path, overrides: list[str] | tuple[str, ...] = ()) -> NightlyConfig:
    """Load a nightly-benchmark YAML (``kind: nightly`` may be left out): its experiment resolved
    and shrunk by ``experiment_overrides``, then ``overrides`` (``experiment.tasks.0.episodes=1``)."""
    return _with_experiment(read_yaml(path), path, overrides)


def _with_experiment(data: dict, path: Path, overrides: list[str] | tuple[str, ...],
                     model: type[NightlyConfig | DiffusionBaselineConfig] = NightlyConfig,
                     ) -> NightlyConfig | DiffusionBaselineConfig:
    """Inline the experiment (its errors name the experiment file), apply both override lists, validate
    as ``model`` (a nightly or a Diffusion Policy baseline: both wrap one experiment)."""
    experiment, source = data.get("experiment"), path
    if isinstance(experiment, str):
        source = _resolve(experiment, path.parent)
        experiment = read_yaml(source)
    if not isinstance(experiment, dict):
        raise ConfigError("must name an experiment file or hold an experiment mapping", file=str(path),
                          field="experiment")
    _inline_tasks(experiment, "tasks", source)
    shrink = data.pop("experiment_overrides", [])
    if not isinstance(shrink, list) or not all(isinstance(text, str) for text in shrink):
        raise ConfigError("must be a list of key=value strings", file=str(path), field="experiment_overrides")
    for text in shrink:
        keys, value = parse_override(text)
        apply_override(experiment, keys, value)
    validate(ExperimentConfig, experiment, str(source))
    data["experiment"] = experiment
    if isinstance(data.get("collabot_episodes"), str) and data["collabot_episodes"]:
        episodes = _resolve(data["collabot_episodes"], path.parent)  # like the experiment: relative to this file
        if not episodes.is_file():
            raise ConfigError(f"file not found: {data['collabot_episodes']}", file=str(path), field="collabot_episodes")
        data["collabot_episodes"] = str(episodes)
    for text in overrides:
        keys, value = parse_override(text)
        apply_override(data, keys, value)
    return validate(model, data, str(path))  # type: ignore[return-value]


def load_paper(path: Path, overrides: list[str] | tuple[str, ...] = ()) -> PaperConfig:
    """Load a paper-tables YAML (``kind: paper`` may be left out): every section's file loaded with
    its own overrides, then ``overrides`` (``table3.runner.kind=processes``) on the whole."""
    return _paper(read_yaml(path), path, overrides)


def _paper(data: dict, path: Path, overrides: list[str] | tuple[str, ...]) -> PaperConfig:
    """Resolve each section to its validated config (errors name the section's file), apply
    ``overrides``, validate the whole."""
    optional = {"dp_baseline": "dp_baseline"} if "dp_baseline" in data else {}
    for section, kind in {**PAPER_SECTIONS, **optional}.items():
        entry = data.get(section)
        if isinstance(entry, str):
            entry = {"file": entry}
        if not isinstance(entry, dict) or not isinstance(entry.get("file"), str) or \
                set(entry) - {"file", "overrides"}:
            raise ConfigError("must be a config file or {file: ..., overrides: [...]}", file=str(path),
                              field=section)
        shrink = entry.get("overrides", [])
        if not isinstance(shrink, list) or not all(isinstance(text, str) for text in shrink):
            raise ConfigError("must be a list of key=value strings", file=str(path), field=f"{section}.overrides")
        source = _resolve(entry["file"], path.parent)
        loaded = load_run_config(source, shrink)
        found = getattr(loaded, "kind", "experiment")
        if found != kind:
            raise ConfigError(f"{source} is a {found} config, {section} needs kind {kind}", file=str(path),
                              field=section)
        data[section] = loaded.model_dump(mode="json")
    for text in overrides:
        keys, value = parse_override(text)
        apply_override(data, keys, value)
    return validate(PaperConfig, data, str(path))  # type: ignore[return-value]
