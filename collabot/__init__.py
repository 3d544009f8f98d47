"""CollaBot: simultaneous collaborative manipulation of large objects by several mobile manipulators."""

import os

# Headless rendering must be chosen before mujoco is first imported, by any submodule.
os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("PYOPENGL_PLATFORM", os.environ["MUJOCO_GL"])

# after the rendering backend is chosen
from collabot.third_party import ignore_installed_packages_syntax_warnings, keep_triton_out, quiet_robosuite

ignore_installed_packages_syntax_warnings()
quiet_robosuite()
keep_triton_out()
