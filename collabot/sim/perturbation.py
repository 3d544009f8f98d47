"""The simulated object made heavier, off-centre or more slippery than the one the team planned for."""

from __future__ import annotations

import mujoco
import numpy as np

from collabot.sim.env import CollaborativeCarryEnv
from collabot.sim.options import PerturbationOptions


def perturb_object(env: CollaborativeCarryEnv, options: PerturbationOptions) -> None:
    """Apply ``options`` to the environment's compiled model (in place, before the rollout).

    The object's body frame is its object frame, so the centre-of-mass offset is added to the body's
    inertial position there; MuJoCo's derived constants are recomputed afterwards.
    """
    if options.nominal:
        return
    model, data, body = env.mj_model, env.mj_data, env.object_body_id
    model.body_mass[body] *= options.mass_scale
    model.body_inertia[body] *= options.mass_scale
    model.body_ipos[body] += np.asarray(options.com_offset_m, dtype=float)
    if options.friction is not None:
        # MuJoCo takes the larger sliding friction of a contact's two geoms: set both sides, the
        # object's geoms and every finger geom, and leave the contacts' stiffness (solref, solimp)
        # mixed as before, so that only the friction changes
        fingers = [name for robot in env.robots for gripper in robot.gripper.values() for name in gripper.contact_geoms]
        geoms = [*np.flatnonzero(model.geom_bodyid == body),
                 *(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name) for name in fingers)]
        model.geom_friction[geoms, 0] = options.friction
    state = data.qpos.copy(), data.qvel.copy()
    mujoco.mj_setConst(model, data)  # uses ``data`` as scratch at qpos0
    data.qpos[:], data.qvel[:] = state
    mujoco.mj_forward(model, data)
