"""robosuite simulation of N mobile manipulators carrying a large object with physical grasps."""
