"""robosuite simulation of N mobile manipulators carrying a large object with physical grasps."""

import os

# Headless rendering must be chosen before mujoco is first imported.
os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("PYOPENGL_PLATFORM", os.environ["MUJOCO_GL"])
