"""Stage 1 approach with OMPL: the base in SE(2), then the arm in joint space, as in the paper.

* Base (``plan_base_path_ompl``): RRT* (or Informed RRT*) over the pivot's (x, y) and heading,
  path-length objective (a radian of turning counts as OMPL's SE(2) weight, half a metre). The
  footprint is the grid route's disc (``base_route.FOOTPRINT_RADIUS`` + ``CLEARANCE`` round the
  yaw pivot, which covers the 0.84 × 0.52 m base and the stowed arm), so the OMPL and A* routes
  answer the same question and ``benchmarks/stage1.py`` compares like with like; the disc does
  not depend on the heading, so OMPL turns the base the short way along the route.
* Arm (``plan_arm_path_ompl``): RRTConnect over the six arm joints within their limits at the
  parked base, every state checked on the MuJoCo model (``PlanningContext.collisions``).

Both try the straight motion first (the usual case: nothing in the way, no search), then search,
then shortcut the path. Determinism: OMPL's seed is reset before each problem; RRT* stops after a
fixed number of iterations and RRTConnect at its first solution, so the time budget is only a cap
and a fixed ``seed`` gives the same path on the same machine unless the cap cuts a search short.
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass
from typing import Literal

import numpy as np
import ompl.base as ob
import ompl.geometric as og

from collabot.errors import StageFailure
from collabot.planning.base_route import CLEARANCE, FOOTPRINT_RADIUS, ROOM_HALF, FloorObstacles
from collabot.planning.context import PlanningContext
from collabot.planning.culprits import involving
from collabot.planning.object_path import se2_problem, seed_ompl, wrap_angle

YAW_WEIGHT = 0.5  # [m/rad] OMPL's SE(2) weight of turning, also used to space the waypoints
START_RELAXED_M = 0.5  # [m] round the start, states need only the start's own clearance (as the grid route)


@dataclass(frozen=True)
class Stage1Options:
    """How the approach is planned.

    Attributes:
        time_budget_s: the most time [s] each search (base, then arm) may take.
        iterations: RRT* iterations for the base; the search ends here (deterministically)
            unless the budget ends it first.
        step_m: spacing [m] of the returned base waypoints (a radian counts ``YAW_WEIGHT`` m).
        resolution_m: spacing [m] of the base's collision checks along a motion; the disc is
            grown by half of it, so the clearance holds between the checks too.
        planner: the base planner, ``"rrtstar"`` or ``"informed_rrtstar"``.
        range_m: the base planner's longest edge [m] (short edges keep RRT* rewiring local).
        arm_resolution_rad: spacing [rad] (joint-space norm) of the arm's collision checks.
        arm_step_rad: largest joint change [rad] between returned arm waypoints.
        seed: OMPL's random seed.
    """

    time_budget_s: float = 1.0
    iterations: int = 500
    step_m: float = 0.05
    resolution_m: float = 0.02
    planner: Literal["rrtstar", "informed_rrtstar"] = "rrtstar"
    range_m: float = 0.5
    arm_resolution_rad: float = 0.05
    arm_step_rad: float = 0.1
    seed: int = 1


class DiscClearance:
    """``FloorObstacles.clearance`` for one point in scalar arithmetic.

    OMPL calls the validity checker once per state, tens of thousands of times per search; numpy's
    per-call overhead would dominate, so the boxes' rotations are computed once here.
    """

    def __init__(self, obstacles: FloorObstacles) -> None:
        self._boxes = [(float(cx), float(cy), float(hx), float(hy), math.cos(yaw), math.sin(yaw))
                       for cx, cy, hx, hy, yaw in obstacles.boxes]
        self._discs = [(float(cx), float(cy), float(r)) for cx, cy, r in obstacles.discs]

    def __call__(self, x: float, y: float) -> float:
        best = ROOM_HALF - max(abs(x), abs(y))
        for cx, cy, hx, hy, c, s in self._boxes:
            dx, dy = x - cx, y - cy
            ox, oy = abs(dx * c + dy * s) - hx, abs(-dx * s + dy * c) - hy
            best = min(best, math.hypot(max(ox, 0.0), max(oy, 0.0)) + min(max(ox, oy), 0.0))
        for cx, cy, r in self._discs:
            best = min(best, math.hypot(x - cx, y - cy) - r)
        return best


def plan_base_path_ompl(ctx: PlanningContext, i: int, q_base_start: np.ndarray, q_base_goal: np.ndarray,
                        obstacles: FloorObstacles, options: Stage1Options = Stage1Options()) -> np.ndarray:
    """(K, 3) base joints of robot ``i`` from ``q_base_start`` to ``q_base_goal`` round ``obstacles``.

    The first row is the start, the last the goal (its yaw may be unwrapped: the joint yaw stays
    continuous and ends exactly there), the rest ``step_m`` apart along the route.

    Raises:
        StageFailure: ``planning_stage1`` at once if the start pivot is inside an obstacle or the
            goal disc lacks its clearance, or if no route is found within the budget.
    """
    start, goal = ctx.pivot_world(i, q_base_start), ctx.pivot_world(i, q_base_goal)
    clearance = DiscClearance(obstacles)
    needed = FOOTPRINT_RADIUS + CLEARANCE + options.resolution_m / 2
    start_clearance = clearance(*start)
    if start_clearance < 0.0:
        raise StageFailure("planning_stage1", f"robot {i}: the base's start pivot is inside an obstacle or wall")
    goal_clearance, nearest = obstacles.nearest(goal)
    if goal_clearance < needed:
        raise StageFailure("planning_stage1", f"robot {i}: the base's goal pose is blocked by {nearest} (clearance "
                                              f"{goal_clearance:.2f} m < {needed:.2f} m)", robots=involving(i, nearest))
    # a start closer to a parked robot than the clearance may still drive out, as on the grid
    relaxed = min(needed, start_clearance)

    def valid(state: ob.State) -> bool:
        x, y = state.getX(), state.getY()
        free = clearance(x, y)
        return free >= needed or (free >= relaxed and math.hypot(x - start[0], y - start[1]) < START_RELAXED_M)

    yaw0 = ctx.base_mounts[i][2]
    yaw_start, yaw_goal = yaw0 + q_base_start[2], yaw0 + q_base_goal[2]
    setup, info, a, b = se2_problem(valid, np.r_[start, yaw_start], np.r_[goal, yaw_goal], options.resolution_m,
                                    options.seed)
    planner = (og.InformedRRTstar if options.planner == "informed_rrtstar" else og.RRTstar)(info)
    planner.setRange(options.range_m)
    path = _solve(setup, info, planner, a, b, options, lambda: planner.numIterations() >= options.iterations,
                  f"robot {i}: no collision-free base route within the planning budget ({options.time_budget_s:.2f} s, "
                  f"{options.iterations} iterations of {options.planner})")
    states = np.array([[s.getX(), s.getY(), s.getYaw()] for s in _states(path)])
    return _base_waypoints(ctx, i, states, q_base_start, q_base_goal, yaw_start, yaw_goal, options.step_m)


def plan_arm_path_ompl(ctx: PlanningContext, q_all: np.ndarray, robot: int, q_goal: np.ndarray, T_w_o: np.ndarray,
                       options: Stage1Options = Stage1Options()) -> np.ndarray:
    """(K, N, n) joints of every robot moving only ``robot``'s arm from ``q_all[robot]`` to ``q_goal``.

    The base stays where ``q_all`` parks it (``q_goal``'s base joints are ignored); the start row
    is left out and the last row is the goal, as ``plan._checked_joint_path`` returns them.

    Raises:
        StageFailure: ``planning_stage1`` at once if the start or goal collides or the goal is
            outside the joint limits, or if no path is found within the budget.
    """
    kin = ctx.robots[robot]
    lower, upper = kin.lower[3:], kin.upper[3:]
    scratch = q_all.copy()

    def hits(arm: np.ndarray) -> list[str]:
        scratch[robot, 3:] = arm
        return ctx.collisions(scratch, T_w_o, grasping=False)

    arm_start, arm_goal = q_all[robot, 3:].copy(), np.asarray(q_goal[3:], dtype=float)
    if np.any(arm_goal < lower) or np.any(arm_goal > upper):
        raise StageFailure("planning_stage1", f"robot {robot}: the arm's goal is outside its joint limits",
                           robots=(robot,))
    for label, arm in (("start", arm_start), ("goal", arm_goal)):
        found = hits(arm)
        if found:
            raise StageFailure("planning_stage1", f"robot {robot}: the arm's {label} collides ({found[0]})",
                               robots=involving(robot, found[0]))
    dof = len(arm_start)
    space = ob.RealVectorStateSpace(dof)
    bounds = ob.RealVectorBounds(dof)
    for j in range(dof):
        bounds.setLow(j, float(lower[j]))
        bounds.setHigh(j, float(upper[j]))
    space.setBounds(bounds)
    seed_ompl(options.seed)
    setup = og.SimpleSetup(space)
    setup.setStateValidityChecker(lambda s: not hits(np.array([s[j] for j in range(dof)])))
    a, b = space.allocState(), space.allocState()
    for state, values in ((a, arm_start), (b, arm_goal)):
        for j in range(dof):
            state[j] = float(values[j])
    setup.setStartAndGoalStates(a, b)
    info = setup.getSpaceInformation()
    info.setStateValidityCheckingResolution(options.arm_resolution_rad / space.getMaximumExtent())
    path = _solve(setup, info, og.RRTConnect(info), a, b, options, lambda: False,
                  f"robot {robot}: no collision-free arm path to the pre-grasp within the planning budget "
                  f"({options.time_budget_s:.2f} s of RRTConnect)")
    vertices = np.array([[s[j] for j in range(dof)] for s in _states(path)])
    arm = _densify(vertices, options.arm_step_rad)
    waypoints = np.repeat(q_all[None], len(arm) - 1, axis=0)
    waypoints[:, robot, 3:] = arm[1:]
    return waypoints


def _solve(setup: og.SimpleSetup, info: ob.SpaceInformation, planner: ob.Planner, start: ob.State, goal: ob.State,
           options: Stage1Options, finished, failure: str) -> og.PathGeometric:
    """The straight motion when it is free, else the planner's path within the budget, shortcut."""
    setup.setPlanner(planner)
    setup.setOptimizationObjective(ob.PathLengthOptimizationObjective(info))
    setup.setup()
    if info.checkMotion(start, goal):
        return og.PathGeometric(info, start, goal)
    deadline = time.perf_counter() + options.time_budget_s
    setup.solve(ob.PlannerTerminationCondition(lambda: finished() or time.perf_counter() > deadline))
    if not setup.haveExactSolutionPath():
        raise StageFailure("planning_stage1", failure)
    path = setup.getSolutionPath()
    og.PathSimplifier(info).simplifyMax(path)
    return path


def _states(path: og.PathGeometric) -> list[ob.State]:
    return [path.getState(k) for k in range(path.getStateCount())]


def _base_waypoints(ctx: PlanningContext, i: int, states: np.ndarray, q_start: np.ndarray, q_goal: np.ndarray,
                    yaw_start: float, yaw_goal: float, step: float) -> np.ndarray:
    """(K, 3) base joints every ``step`` along the (M, 3) SE(2) polyline, heading unwrapped.

    OMPL's headings are wrapped; accumulating their wrapped differences from the start heading
    gives the turn the base makes, which ends on the goal's unwrapped heading up to whole turns
    (none when the goal is aligned to turn the short way): those are spread along the route.
    """
    yaw = yaw_start + np.concatenate([[0.0], np.cumsum(wrap_angle(np.diff(states[:, 2])))])
    xy = states[:, :2]
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(xy, axis=0), axis=1)
                                           + YAW_WEIGHT * np.abs(np.diff(yaw)))])
    yaw = yaw + (yaw_goal - yaw[-1]) * arc / max(arc[-1], 1e-9)
    samples = np.linspace(0.0, arc[-1], max(int(np.ceil(arc[-1] / step)), 1) + 1)
    path = np.array([ctx.base_joints_at_pivot(i, np.array([np.interp(s, arc, xy[:, 0]), np.interp(s, arc, xy[:, 1])]),
                                              float(np.interp(s, arc, yaw))) for s in samples])
    path[0], path[-1] = q_start, q_goal
    return path


def _densify(vertices: np.ndarray, step: float) -> np.ndarray:
    """(K, d) points along the (M, d) polyline, no joint changing more than ``step`` between two."""
    out = [vertices[0]]
    for a, b in itertools.pairwise(vertices):
        count = max(int(np.ceil(np.max(np.abs(b - a)) / step)), 1)
        out.extend(a + (b - a) * s for s in np.linspace(0.0, 1.0, count + 1)[1:])
    return np.array(out)
