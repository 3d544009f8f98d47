"""The robot-model layer below the simulator and the planner: which joints and sites each robot has in the
assembled model, its kinematics, geom ownership, joint trajectories and the gripper's geometry."""
