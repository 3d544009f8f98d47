"""Grasp candidates, the gripper model, and the selectors that choose N collaborative grasps."""

from collabot.grasping.candidates import generate_edge_candidates
from collabot.grasping.grasp import Candidate, GraspPose, Selection
from collabot.grasping.selectors import SELECTORS, select_grasps
from collabot.robots.gripper import ROBOTIQ_2F85, GripperModel

__all__ = [
    "ROBOTIQ_2F85",
    "SELECTORS",
    "Candidate",
    "GraspPose",
    "GripperModel",
    "Selection",
    "generate_edge_candidates",
    "select_grasps",
]
