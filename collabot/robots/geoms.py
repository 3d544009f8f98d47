"""Contact-based collision checks on the simulated model (robot vs environment, object, robots)."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

ENVIRONMENT = -2
OBJECT = -1


@dataclass(frozen=True)
class GeomOwners:
    """Owner of every geom: robot index ≥ 0, ``OBJECT`` or ``ENVIRONMENT``; finger geoms flagged."""

    owner: np.ndarray  # (ngeom,) int
    finger: np.ndarray  # (ngeom,) bool: gripper geoms that may touch the object once grasped
    wheel: np.ndarray  # (ngeom,) bool: base geoms that touch the floor by design
    floor: int  # geom id of the floor

    @classmethod
    def from_model(cls, model: mujoco.MjModel, num_robots: int, object_body: int) -> GeomOwners:
        owner = np.full(model.ngeom, ENVIRONMENT)
        finger = np.zeros(model.ngeom, dtype=bool)
        wheel = np.zeros(model.ngeom, dtype=bool)
        for g in range(model.ngeom):
            body = int(model.geom_bodyid[g])
            name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, body) or ""
            if _is_descendant(model, body, object_body):
                owner[g] = OBJECT
                continue
            for i in range(num_robots):
                if name.startswith((f"mobilebase{i}_", f"robot{i}_", f"gripper{i}_")):
                    owner[g] = i
                    finger[g] = name.startswith(f"gripper{i}_")
                    wheel[g] = name.startswith(f"mobilebase{i}_")
        floor = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor")
        return cls(owner, finger, wheel, floor)


def _is_descendant(model: mujoco.MjModel, body: int, ancestor: int) -> bool:
    while body > 0:
        if body == ancestor:
            return True
        body = int(model.body_parentid[body])
    return False


def find_collisions(
    model: mujoco.MjModel, data: mujoco.MjData, owners: GeomOwners, grasping: bool, depth: float = 0.0
) -> list[str]:
    """Describe forbidden contacts in ``data`` (after ``mj_forward`` / ``mj_collision``).

    Forbidden: robot–environment (except base–floor), robot–robot, robot–object (except the
    fingers while ``grasping``). Object–environment contacts are the planner's business elsewhere.

    Args:
        depth: penetration [m] tolerated before a contact counts.
    """
    found = []
    for k in range(data.ncon):
        contact = data.contact[k]
        if contact.dist > -depth:
            continue
        g1, g2 = int(contact.geom1), int(contact.geom2)
        a, b = owners.owner[g1], owners.owner[g2]
        if a < 0 and b < 0:
            continue
        if a >= 0 and b >= 0 and a == b:
            continue  # self-contacts are left to the robot model's own exclusions
        if OBJECT in (a, b) and grasping and (owners.finger[g1] or owners.finger[g2]):
            continue
        if owners.floor in (g1, g2) and (owners.wheel[g1] or owners.wheel[g2]):
            continue
        n1 = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g1) or str(g1)
        n2 = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g2) or str(g2)
        found.append(f"{n1}–{n2}")
    return found
