"""The verdict of one episode as a person reads it: a short block, not 55 ``key: value`` lines.

``collabot episode`` prints this; ``--json`` prints the full row (``episode_json``).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from collabot.result import PERCEPTION_PARTS, STAGES, EpisodeResult


def _value(value: float, unit: str, scale: float = 1.0, digits: int = 1) -> str:
    """``4.1 cm``; an en dash for a measurement the episode never reached (NaN)."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "–"
    return f"{value * scale:.{digits}f}{unit}"


def episode_summary(result: EpisodeResult, video: Path | None = None) -> str:
    """The verdict (success, or the failure category and reason), the key measurements, the stage
    times and where the video went, in at most a dozen lines."""
    r = result
    lines = [f"{r.task} · episode {r.episode} · seed {r.seed} · {r.num_robots} robots · "
             f"{r.object_id} ({_value(r.object_mass_kg, ' kg')})"]
    lines.append("verdict: SUCCESS" if r.success else f"verdict: FAILED ({r.failure_category}): {r.failure_reason}")
    lines.append(f"final pose: {_value(r.final_position_error_m, ' cm', 100)} / "
                 f"{_value(r.final_angle_error_deg, '°')} from the goal")
    lines.append(f"carry: lift {_value(r.lift_height_m, ' cm', 100)}, max tilt {_value(r.max_tilt_deg, '°')}, "
                 f"max slip {_value(r.max_slip_m, ' cm', 100, 2)}, closed-chain drift "
                 f"{_value(r.chain_drift_m, ' cm', 100)} / {_value(r.chain_drift_deg, '°')}")
    lines.append(f"grasps: labels {r.selected_labels or '–'} of {r.num_candidates} ({r.selector}), "
                 f"ω {_value(r.grasp_omega, '', digits=2)}, MSV {_value(r.grasp_msv, '', digits=3)}, "
                 f"f_max {_value(r.grasp_f_max, '', digits=2)}; grasp sets tried {r.grasp_sets_tried}")
    lines.append(f"forces: grip {_value(r.grip_force_n, ' N', digits=0)} per finger, "
                 f"strongest robot contact with the room or a robot {_value(r.max_contact_force_n, ' N', digits=0)}")
    times = {stage: r.timings[stage] for stage in STAGES if stage in r.timings}
    total = sum(seconds for stage, seconds in times.items() if stage not in PERCEPTION_PARTS)
    lines.append("stage times [s]: " + ", ".join(f"{stage} {seconds:.1f}" for stage, seconds in times.items()
                                                 if stage not in PERCEPTION_PARTS)
                 + f" (total {total:.1f}; {_value(r.sim_time_s, ' s')} simulated)")
    if video is not None:
        lines.append(f"video: {video}")
    return "\n".join(lines)


def episode_json(result: EpisodeResult) -> str:
    """The full row as JSON, NaN (not JSON) as null."""
    row = {key: (None if isinstance(value, float) and math.isnan(value) else value)
           for key, value in result.as_row().items()}
    return json.dumps(row, indent=2)
