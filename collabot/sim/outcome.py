"""Success checks and the failure taxonomy, in the order PROTOCOL.md fixes."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from collabot.geometry import angle_between_rotations
from collabot.sim.options import SuccessOptions
from collabot.sim.rollout import RolloutRecord

CLOSED_CHAIN_LIMIT_M = 0.03
CLOSED_CHAIN_LIMIT_DEG = 5.0
COLLISION_FORCE_LIMIT_N = 50.0


@dataclass(frozen=True)
class Judgement:
    """Outcome of the rollout checks: the first failing check names the category."""

    success: bool
    category: str
    reason: str
    position_error_m: float
    angle_error_deg: float


def judge_rollout(record: RolloutRecord, T_w_end: np.ndarray, options: SuccessOptions,
                  tilt_limit_deg: float | None) -> Judgement:
    """Apply checks 6–10 of PROTOCOL.md to a rollout (1–5 are stage failures upstream).

    ``tilt_limit_deg``: the most the object may tilt while carried (a level carry; PROTOCOL.md's
    10° unless the task says otherwise), None when it need not stay level.
    """
    T = record.final_T_w_o
    position_error = float(np.linalg.norm(T[:3, 3] - T_w_end[:3, 3]))
    angle_error = float(np.rad2deg(angle_between_rotations(T[:3, :3], T_w_end[:3, :3])))
    stop = record.stop
    checks = [
        # a carry stopped for recovery with none after it (``collabot.pipeline.recovery``)
        ("slip_or_drop" if stop is None or stop.robot >= 0 else "closed_chain", stop is not None,
         f"the carry was stopped: {stop.reason}" if stop is not None else ""),
        ("slip_or_drop", record.max_slip_m > options.slip_limit_m,
         f"gripper slipped {100 * record.max_slip_m:.1f} cm relative to the object"),
        ("slip_or_drop", record.object_touched_floor, "the object touched the floor while being carried"),
        ("slip_or_drop", record.lift_height_m < 0.02, f"the object rose only {100 * record.lift_height_m:.1f} cm"),
        ("closed_chain", record.chain_position_drift_m > CLOSED_CHAIN_LIMIT_M
         or record.chain_rotation_drift_deg > CLOSED_CHAIN_LIMIT_DEG,
         f"grippers drifted {100 * record.chain_position_drift_m:.1f} cm / {record.chain_rotation_drift_deg:.1f}°"),
        ("collision", record.max_contact_force_n > COLLISION_FORCE_LIMIT_N,
         f"{record.max_contact_force_n:.0f} N contact {record.contact_pair}"),
        ("constraint", tilt_limit_deg is not None and record.max_tilt_deg > tilt_limit_deg,
         f"tilted {record.max_tilt_deg:.1f}° while carried (limit {tilt_limit_deg}°)"),
        ("pose_error", position_error > options.position_tolerance_m or angle_error > options.angle_tolerance_deg,
         f"final pose off by {100 * position_error:.1f} cm / {angle_error:.1f}°"),
    ]
    for category, failed, reason in checks:
        if failed:
            return Judgement(False, category, reason, position_error, angle_error)
    return Judgement(True, "", "", position_error, angle_error)
