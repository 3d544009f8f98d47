"""Grasp configurations for all N robots: assignment, base placement and arm together.

Each robot gets one of the selected grasps (the assignment with the shortest total base
travel), then several seeded IK restarts over base stand-off, heading offset and the gripper's
180° symmetry; when none of those is valid, restarts with the base shifted to the grip point's
side. A restart counts only if it converges, is collision-free at the grasp and at the
pre-grasp (backed off along the approach), and the best one keeps the most margin to the
joint limits.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from collabot.errors import StageFailure
from collabot.grasping import GraspPose
from collabot.planning.base_route import FloorObstacles
from collabot.planning.context import PlanningContext
from collabot.planning.culprits import involving, robots_named
from collabot.planning.floor_obstacles import BASE_GOAL_CLEARANCE, CARRIED_BASE_RADIUS_M, scene_floor_obstacles
from collabot.planning.ik import solve_ik
from collabot.planning.options import PlanningOptions
from collabot.planning.placement import LATERAL_SHIFTS_M, comes_from_above, goal_nearest, reach_direction
from collabot.robots.kinematics import grasp_to_site
from collabot.robots.options import RobotSpecConfig
from collabot.scene import Scene

FLIP_ABOUT_APPROACH = np.diag([1.0, -1.0, -1.0, 1.0])
# Arm seeds reaching forward with the wrist rolled either way, per arm model and reach height:
# from the downward-pointing home pose DLS rarely finds a horizontal approach with a vertical
# finger line (UR5e: 12/12 of the table seeds converged on three tables, 0–8/12 with the home
# wrist). A chair's seat edge (~0.42 m) is below their reach: from them IK failed on 8/8 chairs,
# from the low seeds, shoulder and elbow opened further down, it converged on 8/8.
LOW_REACH_BELOW_M = 0.6  # grip-site height [m] under which the low seeds are used
# From above (a crate's wall, a chair back's top, grip sites 0.3-0.45 m high) the arm reaches out
# level with the wrist pointing down (from seeds in the home pose's folded, wrist-down posture DLS
# converged on 0/10 of a crate's candidates; from random seeds on 83 of 160 tries over four of
# them, with the shoulder near level); a horizontal finger line
# at a horizontal approach (a bookcase side's front edge) has the forward seeds' wrist rolled a
# quarter turn.
ARM_SEEDS = {
    "UR5e": {
        "table": (np.array([0.0, -1.735, 2.48, -0.7, 1.59, 0.0]), np.array([0.0, -1.735, 2.48, -0.7, -1.59, 0.0])),
        "low": (np.array([0.0, -1.3, 2.0, -0.7, 1.59, 0.0]), np.array([0.0, -1.3, 2.0, -0.7, -1.59, 0.0])),
        "above": (np.array([0.0, -0.3, 1.8, -3.1, -1.57, 0.0]), np.array([0.0, -0.3, 1.8, -3.1, -1.57, 1.571])),
    },
}


def arm_seeds(arm: str, approach_w: np.ndarray, closing_w: np.ndarray, height: float,
              home: np.ndarray) -> tuple[np.ndarray, ...]:
    """The arm seeds for a grasp by how it approaches and closes (the home pose for arms with none)."""
    seeds = ARM_SEEDS.get(arm)
    if seeds is None:
        return (home,)
    if comes_from_above(approach_w):
        return seeds["above"]
    forward = seeds["low" if height < LOW_REACH_BELOW_M else "table"]
    if abs(closing_w[2]) < 0.5:  # the finger line horizontal: the wrist rolled a quarter turn
        return tuple(np.r_[seed[:-1], seed[-1] + np.pi / 2] for seed in forward)
    return forward


@dataclass(frozen=True)
class GraspConfiguration:
    """Robot ``robot``'s joints (n,) at its grasp and pre-grasp, and the grip-site targets."""

    robot: int
    label: int
    q_grasp: np.ndarray
    q_pregrasp: np.ndarray
    T_w_site: np.ndarray
    T_o_site: np.ndarray
    limit_margin: float  # the smaller of joint-limit margin and torque headroom (fractions)


def assign_grasps(ctx: PlanningContext, grasps: list[GraspPose], T_w_o: np.ndarray) -> tuple[int, ...]:
    """Permutation p (robot i takes grasp p[i]) minimising total straight-line base travel."""
    starts = np.array([ctx.base_world(i, q[:3])[:2] for i, q in enumerate(ctx.q_home)])
    targets = np.array([(T_w_o @ g.T_o_g)[:2, 3] for g in grasps])
    return min(
        itertools.permutations(range(len(grasps))),
        key=lambda p: sum(np.linalg.norm(starts[i] - targets[j]) for i, j in enumerate(p)),
    )


GRAVITY_MPS2 = 9.81


@dataclass(frozen=True)
class GraspIKRequest:
    """One joint grasp-IK problem: the N grasps (with their labels) on the object at ``T_w_o``,
    where the bases stand, how the pre-grasp backs off, and the load the arms must hold.

    Attributes:
        object_mass_kg: the carried object's mass; each robot holds an equal share of its weight.
        standoff_m: nominal distance of a base from its grip site along the approach.
        pregrasp_offset_m: pre-grasp back-off along the approach.
        restarts: seeded IK restarts per robot.
        max_torque_fraction: restarts needing more than this share of a joint's torque limit are rejected.
        scene: when given, a base placement must keep stage 1's clearance from the scene's floor
            obstacles and the bases placed before it (``collabot.planning.floor_obstacles``).
    """

    grasps: tuple[GraspPose, ...]
    labels: tuple[int, ...]
    T_w_o: np.ndarray
    object_mass_kg: float
    standoff_m: float
    pregrasp_offset_m: float
    restarts: int
    max_torque_fraction: float = 1.0
    scene: Scene | None = None

    @property
    def payload_n(self) -> float:
        """Each robot's share [N] of the object's weight."""
        return self.object_mass_kg * GRAVITY_MPS2 / len(self.grasps)

    @classmethod
    def for_scene(cls, scene: Scene, grasps: Sequence[GraspPose], labels: Sequence[int], robot: RobotSpecConfig,
                  planning: PlanningOptions) -> GraspIKRequest:
        """The request for ``grasps`` on the scene's object in its initial pose."""
        return cls(tuple(grasps), tuple(labels), scene.T_w_init, scene.object.mass, robot.base_standoff_m,
                   planning.pregrasp_offset_m, planning.ik_restarts, robot.max_torque_fraction, scene)


def solve_grasp_configurations(ctx: PlanningContext, request: GraspIKRequest) -> list[GraspConfiguration]:
    """IK for every robot's grasp, jointly collision-checked.

    Among valid restarts each robot keeps the one with the most headroom: the smaller of its
    joint-limit margin and its torque headroom when holding its share of the object's weight.

    Raises:
        StageFailure: ``ik_infeasible`` naming the robot and grasp that had no valid solution.
    """
    grasps, T_w_o = list(request.grasps), request.T_w_o
    order = assign_grasps(ctx, grasps, T_w_o)
    configs: list[GraspConfiguration] = []
    # the robots not placed yet are parked out of the way, as the floor model leaves them out:
    # with six robots round a table one's grasp stood where another waited at home
    q_all = ctx.parked()
    pivots: dict[int, np.ndarray] = {}
    label_of = {i: request.labels[j] for i, j in enumerate(order)}
    for i, j in enumerate(order):
        floor = scene_floor_obstacles(request.scene, pivots) if request.scene is not None else None
        try:
            config = _solve_one(ctx, i, grasps[j], request.labels[j], q_all, request, floor)
        except StageFailure as failure:  # the robots not yet placed are parked: not their grasps' doing
            raise failure.blaming({r: label_of[r] for r in range(i + 1)}) from None
        configs.append(config)
        q_all[i] = config.q_grasp
        pivots[i] = ctx.pivot_world(i, config.q_pregrasp[:3])
    hits = ctx.collisions(q_all, T_w_o, grasping=False)
    if hits:
        raise StageFailure("ik_infeasible", f"robots collide at their grasp configurations: {hits[0]}",
                           robots=robots_named(hits[0])).blaming(label_of)
    return configs


def _solve_one(ctx: PlanningContext, i: int, grasp: GraspPose, label: int, q_all: np.ndarray,
               request: GraspIKRequest, floor: FloorObstacles | None) -> GraspConfiguration:
    """Robot ``i``'s best configuration for ``grasp``: seeds with the base behind the grip point
    first, then (only if none is valid) seeds with the base shifted sideways."""
    T_w_o = request.T_w_o
    height = float(grasp_to_site(T_w_o @ grasp.T_o_g)[2, 3])
    seeds_of_arm = arm_seeds(ctx.arm, T_w_o[:3, :3] @ grasp.approach, T_w_o[:3, :3] @ grasp.closing, height,
                             ctx.q_home[i][3:])
    behind = itertools.product((request.standoff_m, request.standoff_m - 0.07, request.standoff_m + 0.08), (0.0,),
                               (0, 1), seeds_of_arm, (0.0, 0.3, -0.3))
    # one arm seed per shift and flip, so that the budget reaches the wider shifts
    sideways = itertools.product((request.standoff_m,), LATERAL_SHIFTS_M, (0, 1), seeds_of_arm[:1], (0.0,))
    reasons: list[str] = []
    for seeds in (behind, sideways):
        best: GraspConfiguration | None = None
        for seed in itertools.islice(seeds, request.restarts):
            config = _try_seed(ctx, i, grasp, label, q_all, request, floor, *seed, reasons)
            if config is not None and (best is None or config.limit_margin > best.limit_margin):
                best = config
        if best is not None:
            return best
    common = max(set(reasons), key=reasons.count) if reasons else "no seeds"
    raise StageFailure("ik_infeasible", f"robot {i}, grasp {label}: {common}", robots=involving(i, common))


def _try_seed(ctx: PlanningContext, i: int, grasp: GraspPose, label: int, q_all: np.ndarray, request: GraspIKRequest,
              floor: FloorObstacles | None, distance: float, lateral: float, flip: int, arm_seed: np.ndarray,
              heading: float, reasons: list[str]) -> GraspConfiguration | None:
    """One IK restart: the base ``distance`` behind the grip point and ``lateral`` to its side
    (turned to face it, then by ``heading``), the gripper flipped or not; the configuration if it
    is valid, else None with the reason appended to ``reasons``."""
    T_w_o = request.T_w_o
    kin = ctx.robots[i]
    T_o_g = grasp.T_o_g @ (FLIP_ABOUT_APPROACH if flip else np.eye(4))
    T_w_site = grasp_to_site(T_w_o @ T_o_g)
    approach = T_w_o[:3, :3] @ grasp.approach
    a_xy = reach_direction(T_w_site[:3, 3], approach, T_w_o)
    base_xy = T_w_site[:2, 3] - distance * a_xy + lateral * np.array([-a_xy[1], a_xy[0]])
    facing = a_xy if lateral == 0.0 else T_w_site[:2, 3] - base_xy  # (the first: as before, to the bit)
    yaw = np.arctan2(facing[1], facing[0]) + heading
    q0 = np.r_[ctx.base_joints(i, np.array([base_xy[0], base_xy[1], yaw])), arm_seed]
    # a shifted base stays where it was put, the arm reaching (else IK slides it back behind the grip)
    shifted = lateral != 0.0
    result = solve_ik(kin, ctx.data, T_w_site, q0, q_posture=q0, posture_weights=kin.weights(1.0, 1.0),
                      max_iterations=300, fixed_base=shifted)
    if not result.converged:
        reasons.append("no convergence")
        return None
    T_pre = T_w_site.copy()
    T_pre[:3, 3] -= request.pregrasp_offset_m * approach
    pre = solve_ik(kin, ctx.data, T_pre, result.q, q_posture=result.q, posture_weights=kin.weights(5.0, 1.0),
                   fixed_base=shifted)
    if not pre.converged:
        reasons.append("pre-grasp unreachable")
        return None
    if floor is not None:
        clearance, nearest = floor.nearest(ctx.pivot_world(i, pre.q[:3]))
        if clearance < BASE_GOAL_CLEARANCE:
            reasons.append(f"base closer than stage 1's {BASE_GOAL_CLEARANCE:.2f} m to {nearest}")
            return None
    if request.scene is not None:  # the formation is carried: stage 2 refuses a base disc in a box at the goal
        clearance, nearest = goal_nearest(request.scene, ctx.pivot_world(i, result.q[:3]))
        if clearance < CARRIED_BASE_RADIUS_M:
            reasons.append(f"base at the goal closer than stage 2's {CARRIED_BASE_RADIUS_M:.2f} m to {nearest}")
            return None
    hits = []
    for q_i in (result.q, pre.q):
        q_check = q_all.copy()
        q_check[i] = q_i
        hits += ctx.collisions(q_check, T_w_o, grasping=False)
    if hits:
        reasons.append(f"collision {hits[0]}")
        return None
    torque = kin.static_torque_fraction(ctx.data, result.q, request.payload_n)
    if torque > request.max_torque_fraction:
        reasons.append(f"needs {100 * torque:.0f}% of a joint's torque")
        return None
    margin = min(_limit_margin(kin.lower, kin.upper, result.q), 1.0 - torque)
    return GraspConfiguration(i, label, result.q, pre.q, T_w_site, np.linalg.inv(T_w_o) @ T_w_site, margin)


def _limit_margin(lower: np.ndarray, upper: np.ndarray, q: np.ndarray) -> float:
    """Smallest distance to a joint limit as a fraction of that joint's range (limited joints only)."""
    limited = np.isfinite(lower) & np.isfinite(upper)
    span = upper[limited] - lower[limited]
    return float(np.min(np.minimum(q[limited] - lower[limited], upper[limited] - q[limited]) / span))

