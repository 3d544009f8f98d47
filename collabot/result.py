"""EpisodeResult: one row of every table (DESIGN.md section 3)."""

from __future__ import annotations

from dataclasses import dataclass, field, fields

FAILURE_CATEGORIES = (
    "perception", "vlm_error", "local_grasp", "ik_infeasible", "planning_stage1", "planning_stage2",
    "slip_or_drop", "closed_chain", "collision", "constraint", "pose_error",
)
# "model" is checking out the scene's simulated MuJoCo model for the planner (built once per
# episode and shared by perception, planning and the rollout: ``collabot.sim.env_pool``; its
# build is counted in the first stage that needs it); "rollout" includes the model's reset.
# "capture", "segment" and "fuse" are parts of "perception" (camera source only).
STAGES = (
    "scene", "perception", "capture", "segment", "fuse", "candidates", "selection", "refine", "model", "ik",
    "stage1", "stage2", "rollout",
)
PERCEPTION_PARTS = frozenset({"capture", "segment", "fuse"})


@dataclass(frozen=True)
class EpisodeResult:
    """Outcome, measurements and per-stage wall times [s] of one episode.

    ``failure_category`` is empty on success, else one of ``FAILURE_CATEGORIES``.
    Measurements of stages that did not run are NaN.
    """

    task: str
    episode: int
    seed: int
    success: bool
    failure_category: str
    failure_reason: str
    object_id: str
    object_mass_kg: float
    num_robots: int
    perception_source: str
    selector: str
    num_candidates: int = 0
    selected_labels: str = ""
    numbered_image: str = ""  # PNG of the K labels on view s_i (a JSON of their pixels beside it)
    segmentation_iou: float = float("nan")  # mean over views, against the simulator's masks
    cloud_accuracy_m: float = float("nan")  # mean distance fused cloud → true surface
    cloud_chamfer_m: float = float("nan")  # mean of accuracy and completeness
    cloud_coverage: float = float("nan")  # fraction of the true surface within 1 cm of the cloud
    cloud_chamfer_visible_m: float = float("nan")  # Chamfer against the surface some camera saw
    cloud_coverage_visible: float = float("nan")  # fraction of the seen surface within 1 cm of the cloud
    cloud_points: int = 0
    camera_pose_error_m: float = float("nan")  # largest camera position error, estimated poses only
    camera_pose_error_deg: float = float("nan")
    grasp_omega: float = float("nan")  # ω of the executed grasps (true mass and CoM, μ of the grasp stage)
    grasp_msv: float = float("nan")
    grasp_f_max: float = float("nan")  # NaN when the contact-force problem is infeasible
    grasp_metric_status: str = ""
    final_position_error_m: float = float("nan")
    final_angle_error_deg: float = float("nan")
    max_slip_m: float = float("nan")
    max_tilt_deg: float = float("nan")
    lift_height_m: float = float("nan")
    chain_drift_m: float = float("nan")
    chain_drift_deg: float = float("nan")
    planned_chain_error_m: float = float("nan")
    object_path_length_m: float = float("nan")  # the planned carry (metres plus 0.5 m per radian turned)
    # 1: the selection's set was planned; more: next-best sets were needed (on a planning failure:
    # how many the planner tried)
    grasp_sets_tried: int = 0
    # carries stopped on incipient slip or drift, set down and planned again with another grasp set
    # (``stages.recovery``), and why each was stopped
    recoveries: int = 0
    recovery_log: str = ""
    max_contact_force_n: float = float("nan")
    grip_force_n: float = float("nan")  # one finger's mean push on the object while carried (rollout)
    load_share_max: float = float("nan")  # the most-loaded robot's share of the lift while moving (1/N is even)
    # the largest robot's interaction wrench (the part of the grippers' wrenches on the object in the
    # grasp matrix's null space) while carried: median and maximum [N, N·m]
    interaction_force_median_n: float = float("nan")
    interaction_force_max_n: float = float("nan")
    interaction_torque_median_nm: float = float("nan")
    interaction_torque_max_nm: float = float("nan")
    load_shares: str = ""  # every robot's share, in robot order
    sim_time_s: float = float("nan")
    timings: dict[str, float] = field(default_factory=dict)

    def as_row(self) -> dict:
        """Flat dict for CSV: timings become ``time_<stage>_s`` columns."""
        row = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "timings"}
        for stage in STAGES:
            row[f"time_{stage}_s"] = self.timings.get(stage, float("nan"))
        return row
