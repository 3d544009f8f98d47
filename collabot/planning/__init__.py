"""Collaborative motion planning: kinematics, IK, approach paths, object path, closed chain, timing."""
