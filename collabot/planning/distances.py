"""Closest robot–obstacle points for the reactive controller's collision dampers.

Distances come straight from MuJoCo's ``mj_geomDistance`` between each robot's collision geoms
and the room's static collision geoms, so the dampers see the same shapes the contact check
does (no second sphere model to keep in step). The floor is left out: the base stands on it by
design, and the arms never reach down that far while carrying.
"""

from __future__ import annotations

from typing import NamedTuple

import mujoco
import numpy as np

from collabot.planning.context import PlanningContext
from collabot.robots.geoms import ENVIRONMENT


class ClosestPoint(NamedTuple):
    """The nearest point pair between one robot body and one obstacle geom (world frame).

    Attributes:
        robot: robot index.
        body: MuJoCo body the robot point belongs to (its Jacobian moves the point).
        robot_point: (3,) point on the robot's surface [m].
        obstacle_point: (3,) point on the obstacle's surface [m].
        distance: signed distance [m]; negative while the two penetrate.
    """

    robot: int
    body: int
    robot_point: np.ndarray
    obstacle_point: np.ndarray
    distance: float


def colliding_geoms(model: mujoco.MjModel) -> np.ndarray:
    """(ngeom,) True for geoms that take part in contacts (visual-only geoms have both masks zero)."""
    return (model.geom_contype != 0) | (model.geom_conaffinity != 0)


def obstacle_geoms(ctx: PlanningContext) -> np.ndarray:
    """Ids of the static collision geoms of the room, floor excluded."""
    mask = colliding_geoms(ctx.model) & (ctx.owners.owner == ENVIRONMENT)
    mask[ctx.owners.floor] = False
    return np.flatnonzero(mask)


def place_robots(ctx: PlanningContext, q: np.ndarray) -> None:
    """Write (N, n) ``q`` into the scratch data and update positions and Jacobian terms once for all robots."""
    for kin, q_i in zip(ctx.robots, q, strict=True):
        ctx.data.qpos[kin.qpos_addr] = q_i
    mujoco.mj_kinematics(ctx.model, ctx.data)
    mujoco.mj_comPos(ctx.model, ctx.data)


def closest_obstacles(ctx: PlanningContext, q: np.ndarray, max_distance: float) -> list[ClosestPoint]:
    """Per (robot body, obstacle geom) the nearest point pair closer than ``max_distance`` [m].

    Robots are placed at (N, n) ``q`` in the scratch data (kinematics updated, so Jacobians at
    the returned points can be taken right after). One pair per body rather than per geom: a
    body's geoms share one Jacobian, so their nearest one is the binding constraint.
    """
    place_robots(ctx, q)
    obstacles = obstacle_geoms(ctx)
    robot_geoms = colliding_geoms(ctx.model) & (ctx.owners.owner >= 0)
    fromto = np.zeros(6)
    best: dict[tuple[int, int], ClosestPoint] = {}
    for g in np.flatnonzero(robot_geoms):
        robot, body = int(ctx.owners.owner[g]), int(ctx.model.geom_bodyid[g])
        for o in obstacles:
            d = mujoco.mj_geomDistance(ctx.model, ctx.data, int(g), int(o), max_distance, fromto)
            if d >= max_distance:
                continue
            key = (body, int(o))
            if key not in best or d < best[key].distance:
                best[key] = ClosestPoint(robot, body, fromto[:3].copy(), fromto[3:].copy(), float(d))
    return sorted(best.values(), key=lambda c: c.distance)
