"""A deliberately bad grasp for the slip tests: the fingers' tips alone on the wood."""

from __future__ import annotations

from dataclasses import replace

from collabot.grasping import ROBOTIQ_2F85, GraspPose


def fingertip_grasp(grasp: GraspPose, rim_depth_m: float, overlap_m: float) -> GraspPose:
    """``grasp`` (its origin ``rim_depth_m`` in from the edge) backed off along its approach until
    the fingers overlap the edge by ``overlap_m`` by the gripper box model: a deliberately bad grasp.

    The simulated Robotiq's pads reach a little beyond the model's fingertip, so a small negative
    overlap leaves only their tips on the wood (at +4 mm the fingers' squeeze, 86 N median over the
    Table III carries, still held the table).
    """
    reach = rim_depth_m + ROBOTIQ_2F85.finger_tip_extent  # how far the fingers now overlap the wood
    T = grasp.T_o_g.copy()
    T[:3, 3] -= grasp.approach * (reach - overlap_m)
    return replace(grasp, T_o_g=T)
