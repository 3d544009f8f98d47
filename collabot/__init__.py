"""CollaBot: simultaneous collaborative manipulation of large objects by several mobile manipulators.

Layers. ``collabot/`` is the library: typed data and stage functions, no Prefect. It never imports
``tasks`` (the cached Prefect tasks) or ``flows`` (the flows and the command line); they import it.
Inside it a package imports only packages listed before it here (``tests/test_layers.py`` checks
this from the source, so a cycle cannot creep back in):

1. foundations: ``errors``, ``options`` (strict config models, YAML), ``geometry``, ``artifacts``,
   ``store`` (the artifact store), ``result``, ``checkpoints``, ``devices``, ``provenance``
2. ``objects`` (furniture models), ``robots`` (robot index, actuator settings, kinematics, geom
   ownership, joint trajectories, the gripper's geometry), ``scene`` (a task's options and the
   seeded scene)
3. ``sim`` (the robosuite environment, rollout, checks), ``perception``
4. ``grasping`` (candidates, selectors, refinement, metrics), ``vlm``
5. ``data`` (DA²-style datasets), ``planning`` (IK, stage 1, stage 2, timing)
6. ``lognet`` (the learned local grasps)
7. ``pipeline`` (the episode's stage table and the runner that walks it)
8. ``benchmarking``, ``baselines`` (the Diffusion Policy), ``doctor``
9. ``config`` (every root config and its loader: it composes the stages' options)
10. ``report`` (tables, plots, comparisons)

Each stage's options live beside it (``perception/options.py``, ``planning/options.py``, ...).
"""

import os

# Headless rendering must be chosen before mujoco is first imported, by any submodule.
os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("PYOPENGL_PLATFORM", os.environ["MUJOCO_GL"])

# after the rendering backend is chosen
from collabot.third_party import ignore_installed_packages_syntax_warnings, keep_triton_out, quiet_robosuite

ignore_installed_packages_syntax_warnings()
quiet_robosuite()
keep_triton_out()
