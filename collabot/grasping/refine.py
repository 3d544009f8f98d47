"""Local refinement of the selected grasps so the object hangs level between them.

The selector chooses grasp *regions* among K labels; the exact pose within a few centimetres is
a local decision (the paper's split of global coordination and local pose generation). A
table held at its top by pinch grasps hangs like a pendulum with its centre of mass only a few
centimetres below the grasp line, so an offset of 1 cm already tilts it by about 10°. Sliding
each grasp along its edge brings the centre of mass onto the grasp line (N = 2) or inside the
grasp polygon (N ≥ 3); every shifted grasp is re-checked as a valid antipodal, collision-free pinch.
"""

from __future__ import annotations

import itertools

import numpy as np

from collabot.errors import StageFailure
from collabot.grasping.candidates import antipodal_pinch, top_slab
from collabot.grasping.grasp import GraspPose
from collabot.grasping.selectors import hull_distance
from collabot.grasping.strips import strip_pinch
from collabot.perception import PointCloud
from collabot.robots.gripper import GripperModel


def refine_for_balance(
    grasps: list[GraspPose],
    cloud: PointCloud,
    T_w_o: np.ndarray,
    com_o: np.ndarray,
    gripper: GripperModel,
    friction: float,
    search: float = 0.06,
    step: float = 0.01,
) -> list[GraspPose]:
    """Shift each grasp along its edge by up to ``search`` [m] to centre the CoM between the grasps.

    Shifts are searched on a grid of ``step``; ties prefer the smallest total shift. Grasps whose
    shifted pinch is invalid keep their original pose.
    """
    offsets = np.arange(-search, search + 1e-9, step)
    underside_seen = _underside_seen(cloud)
    options = [_shifted_options(g, offsets, cloud, T_w_o, gripper, friction, underside_seen) for g in grasps]
    best = list(grasps)
    best_cost = _cost(best, com_o, 0.0)
    for combo in itertools.product(*options) if len(grasps) <= 3 else []:
        chosen = [g for g, _ in combo]
        cost = _cost(chosen, com_o, sum(abs(s) for _, s in combo))
        if cost < best_cost - 1e-12:
            best, best_cost = chosen, cost
    return best


def _underside_seen(cloud: PointCloud) -> bool:
    """The rim sampler's slab inference: whether a rim pinch's lower contact must be seen (True where
    the cloud has no flat top, whose grasps are all thin-edge pinches checked without it)."""
    try:
        return top_slab(cloud.points, cloud.normals)[2]
    except StageFailure:
        return True


def _cost(grasps: list[GraspPose], com_o: np.ndarray, total_shift: float) -> float:
    centers = np.array([g.T_o_g[:2, 3] for g in grasps])
    return hull_distance(com_o[:2], centers) + 1e-3 * total_shift


def _shifted_options(
    grasp: GraspPose, offsets: np.ndarray, cloud: PointCloud, T_w_o: np.ndarray, gripper: GripperModel,
    friction: float, underside_seen: bool,
) -> list[tuple[GraspPose, float]]:
    """Valid shifted copies of ``grasp`` along its edge (gripper z axis), with their shifts.

    A rim pinch (closing vertical) is re-checked as the rim sampler checks it, any other pinch as the
    thin-edge sampler does."""
    T_o_w = np.linalg.inv(T_w_o)
    tangent = grasp.T_o_g[:3, 2].copy()
    tangent[2] = 0.0
    if np.linalg.norm(tangent) < 1e-6:
        return [(grasp, 0.0)]
    tangent /= np.linalg.norm(tangent)
    found: list[tuple[GraspPose, float]] = [(grasp, 0.0)]
    for s in offsets:
        if abs(s) < 1e-12:
            continue
        center_w = T_w_o @ np.r_[grasp.T_o_g[:3, 3] + s * tangent, 1.0]
        approach_w = T_w_o[:3, :3] @ grasp.approach
        if abs(grasp.closing[2]) > 0.9:
            pinch = antipodal_pinch(center_w[:3], approach_w, cloud.points, cloud.normals, grasp.width, gripper,
                                    friction, underside_seen=underside_seen)
        else:
            pinch = strip_pinch(center_w[:3], approach_w, T_w_o[:3, :3] @ grasp.closing, grasp.width, cloud.points,
                                gripper)
        if pinch is None:
            continue
        T_w_g, contacts_w, inward_w = pinch
        found.append((GraspPose(
            T_o_g=T_o_w @ T_w_g,
            width=grasp.width,
            contacts=contacts_w @ T_o_w[:3, :3].T + T_o_w[:3, 3],
            normals=inward_w @ T_o_w[:3, :3].T,
        ), float(s)))
    return found


def align_with_turn_axis(
    grasps: list[GraspPose], cloud: PointCloud, T_w_o: np.ndarray, com_o: np.ndarray, axis_o: np.ndarray,
    gripper: GripperModel, friction: float,
) -> list[GraspPose]:
    """Two grasps facing each other along ``axis_o`` (object frame), slid along their edges so the
    line between them passes over the centre of mass across that axis.

    When the object is turned over about that axis (a chair laid on its back), gravity then pulls
    through the grasp line and the grippers only roll their wrists; a line off the centre of mass
    would twist the object in the pinch. Other grasp sets, and shifts whose pinch is invalid, are
    returned unchanged.
    """
    axis = np.asarray(axis_o, dtype=float) / np.linalg.norm(axis_o)
    across = np.cross(axis, [0.0, 0.0, 1.0])
    if len(grasps) != 2 or np.linalg.norm(across) < 1e-6 or \
            any(abs(g.approach @ axis) < 0.9 for g in grasps):
        return grasps
    across /= np.linalg.norm(across)
    underside_seen = _underside_seen(cloud)
    aligned = []
    for grasp in grasps:
        tangent = grasp.T_o_g[:3, 2].copy()
        tangent[2] = 0.0
        along = float(tangent @ across) / max(np.linalg.norm(tangent), 1e-12)
        if abs(along) < 0.5:
            aligned.append(grasp)
            continue
        shift = float((com_o - grasp.T_o_g[:3, 3]) @ across) / along
        options = _shifted_options(grasp, np.array([shift]), cloud, T_w_o, gripper, friction, underside_seen)
        aligned.append(options[-1][0])  # the shifted pinch when valid, else the grasp itself
    return aligned
