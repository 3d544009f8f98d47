"""Stage 2 object path with OMPL: carry the object level around the room's obstacles.

The object lifts vertically, travels at carry height while turning only about z, and is put
down vertically (the lift and lower segments are the straight path's). Keep-level is enforced
one of two ways, both measured by ``benchmarks/object_path.py``:

* ``space="reduced"`` (default): plan in SE(2) = (x, y, yaw) at carry height, so every state is
  level by construction and OMPL explores only three dimensions.
* ``space="constrained"``: plan over the pose (x, y, z, roll, pitch, yaw) as one RealVector in
  OMPL's ``ProjectedStateSpace`` with the constraint z = carry height, roll = pitch = 0 (analytic,
  constant Jacobian). About as fast per iteration but its paths come out longer (each
  projection and geodesic step costs, and yaw is a bounded real): kept as the measured alternative.

Collision model: a level object over floor boxes collides exactly when their floor projections
overlap, so the object is its convex floor outline (``footprint.outline``) grown by
``clearance_m``, the band where the robots stand around it while carrying (0.6 m by default:
about a base's 0.52 m width beside the grip; robots standing farther out are not covered). That inflated
polygon is tested against every obstacle box (separating axes) and must stay inside the walls.
The robots' bases are not planned here; the band keeps room for them, and ``follow_object_path``
checks the arms and bases waypoint by waypoint.

Determinism: OMPL's global seed is set before each problem is built and RRT* stops after a
fixed number of iterations (the time budget is only a cap), so a fixed ``seed`` gives the same
path on the same machine unless the cap cuts the search short.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Literal, NamedTuple

import numpy as np
import ompl.base as ob
import ompl.geometric as og
import ompl.util as ou

from collabot.errors import StageFailure
from collabot.geometry import make_transform, rotation_about_z, yaw_of
from collabot.objects import ObjectModel
from collabot.planning.base_route import ROOM_HALF
from collabot.planning.carry import ObjectPath, plan_object_path
from collabot.planning.footprint import edge_normals, inflate, outline, rectangle
from collabot.scene import Scene, StaticBox

YAW_WEIGHT = 0.5  # [m/rad] one radian of turning counts as half a metre, as in the straight path
FINAL_MARGIN_M = 0.02  # [m] clearance of the carried outline on the straight last stretch to a staging goal

ou.setLogLevel(ou.LogLevel.LOG_WARN)  # OMPL's per-solve info lines would flood episode logs


class CarryProblem(NamedTuple):
    """What stage 2 needs from a scene: the object, its start and goal poses, the fixed boxes."""

    object: ObjectModel
    T_w_init: np.ndarray
    T_w_end: np.ndarray
    obstacles: tuple[StaticBox, ...] = ()
    # object-frame convex floor pieces of what is carried (the object, the robots holding it and
    # their arms' corridors), each (M, 2); None: the object's own outline, grown by ``clearance_m``
    # for robots anywhere around it
    carried_outline: Sequence[np.ndarray] | None = None
    # the robot each piece belongs to (None: the object), for naming who blocks a start or goal
    piece_robots: Sequence[int | None] | None = None


@dataclass(frozen=True)
class ObjectPathOptions:
    """How the object path is planned.

    Attributes:
        clearance_m: margin [m] around the object's outline kept free for the robots.
        step_m: spacing [m] of the returned waypoints (a radian counts as ``YAW_WEIGHT`` m).
        time_budget_s: the most time [s] the planner may search.
        iterations: RRT* iterations; the search ends here (deterministically) unless the budget ends it first.
        resolution_m: spacing [m] of OMPL's collision checks along a motion (the checked footprint
            grows with it, so the clearance holds between the checks too).
        planner: ``"rrtstar"`` or ``"informed_rrtstar"`` (path-length objective for both).
        space: ``"reduced"`` (SE(2) at carry height) or ``"constrained"`` (6-D pose, keep-level constraint).
        seed: OMPL's random seed.
    """

    clearance_m: float = 0.6
    step_m: float = 0.05
    time_budget_s: float = 1.0
    iterations: int = 300
    resolution_m: float = 0.03
    planner: Literal["rrtstar", "informed_rrtstar"] = "rrtstar"
    space: Literal["reduced", "constrained"] = "reduced"
    seed: int = 1


class FootprintChecker:
    """Collision test of the inflated level footprint at (x, y, yaw) against walls and boxes.

    The footprint is one or more convex pieces (the object's outline, each robot's base disc and
    the corridor its arm spans to the grasp): a union, so a formation does not claim the floor
    between its robots. Called tens of thousands of times per search, so the separating-axis
    test is split to do the least work per call: the obstacle boxes are axis-aligned, so their
    two axes are one bounding-box comparison in the world; each piece's own axes are tested in
    the object frame, where its extent along each of them is a constant computed once.
    """

    def __init__(self, polygon: np.ndarray | Sequence[np.ndarray], obstacles: tuple[StaticBox, ...],
                 room_half: float = ROOM_HALF) -> None:
        pieces = [polygon] if isinstance(polygon, np.ndarray) else list(polygon)
        self._pieces = []
        for piece in pieces:
            normals = edge_normals(piece).T  # (2, M)
            extent = piece @ normals
            self._pieces.append((piece, normals, extent.min(axis=0), extent.max(axis=0)))
        self._radius = max(float(np.linalg.norm(piece, axis=1).max()) for piece in pieces)
        self._room_half = room_half
        self._boxes = []
        for box in obstacles:
            corners = rectangle(box.center[0], box.center[1], box.half_size[0], box.half_size[1])
            self._boxes.append((box.name, corners, corners.min(axis=0), corners.max(axis=0),
                                float(box.center[0]), float(box.center[1]), float(np.linalg.norm(box.half_size[:2]))))

    def hit(self, x: float, y: float, yaw: float) -> str | None:
        """Name of what the footprint at (x, y, yaw) overlaps (``"wall"`` or a box's name), None if free."""
        c, s = math.cos(yaw), math.sin(yaw)
        to_world = np.array([[c, s], [-s, c]])  # row vectors: p_w = p_o @ to_world + (x, y)
        placed = [piece @ to_world + (x, y) for piece, *_ in self._pieces]
        bounds = [(p.min(axis=0), p.max(axis=0)) for p in placed]
        for low, high in bounds:
            if min(low[0], low[1]) < -self._room_half or max(high[0], high[1]) > self._room_half:
                return "wall"
        for name, corners, box_low, box_high, cx, cy, radius in self._boxes:
            if math.hypot(cx - x, cy - y) >= self._radius + radius:
                continue  # bounding circles apart
            local = None
            for (_, normals, piece_low, piece_high), (low, high) in zip(self._pieces, bounds, strict=True):
                if (high <= box_low).any() or (box_high <= low).any():
                    continue  # separated along a box axis
                local = ((corners - (x, y)) @ to_world.T) if local is None else local
                extent = local @ normals
                if not ((extent.min(axis=0) >= piece_high) | (extent.max(axis=0) <= piece_low)).any():
                    return name
        return None


def plan_object_path_ompl(
    problem: Scene | CarryProblem | tuple, lift: float, options: ObjectPathOptions = ObjectPathOptions(),
    ends: CarryEnds | None = None,
) -> ObjectPath:
    """Collision-free level object path: vertical lift, planned carry at lift height, vertical lower.

    Args:
        problem: a scene, or (object, T_w_init, T_w_end, obstacles).
        lift: carry height [m] above the start pose.
        ends: ``carry_ends`` of this problem and options, when the caller has checked them already.

    Raises:
        StageFailure: ``planning_stage2`` if the start or goal footprint collides, or no path is
            found within the time budget.
    """
    if isinstance(problem, Scene):
        problem = CarryProblem(problem.object, problem.T_w_init, problem.T_w_end, problem.obstacles)
    elif not isinstance(problem, CarryProblem):
        problem = CarryProblem(*problem)
    ends = ends or carry_ends(problem, options)
    plan = _plan_reduced if options.space == "reduced" else _plan_constrained
    states = plan(ends.checker, ends.start, ends.goal, problem.T_w_init[2, 3] + lift, options)
    if ends.initial is not None:
        states = np.vstack([ends.initial, states])
    if ends.final is not None:
        states = np.vstack([states, ends.final])
    straight = plan_object_path(problem.T_w_init, problem.T_w_end, lift, options.step_m)
    heights = (problem.T_w_init[2, 3] + lift, problem.T_w_end[2, 3] + lift)
    return ObjectPath(lift=straight.lift, move=_waypoints(states, heights, options.step_m), lower=straight.lower)


class CarryEnds(NamedTuple):
    """The ends of the carry's search: its footprint checker, the pose it starts from and the pose
    it plans to ((x, y, yaw) each), the goal itself when that pose is a staging pose before it, and
    the object's start when the search starts from a departure pose after it (else None)."""

    checker: FootprintChecker
    start: np.ndarray
    goal: np.ndarray
    final: np.ndarray | None
    initial: np.ndarray | None = None


def carry_ends(problem: CarryProblem, options: ObjectPathOptions = ObjectPathOptions()) -> CarryEnds:
    """Check the carry's start and goal footprints and find its staging pose, before any search
    (cheap: the planner calls it right after IK, so a formation that cannot stand at the goal
    fails before stage 1 is planned for it).

    Raises:
        StageFailure: ``planning_stage2`` naming the obstacle, with the robots whose pieces of the
            formation meet it (none when the object's own outline does).
    """
    pieces = [outline(problem.object.parts)] if problem.carried_outline is None else list(problem.carried_outline)
    # OMPL checks states resolution_m apart (a radian counting YAW_WEIGHT m): a point of the
    # footprint moves at most max(YAW_WEIGHT, r) * resolution_m from the nearest checked state, so
    # growing the checked footprint by that much keeps the clearance along the continuous path
    reach = max(float(np.linalg.norm(piece, axis=1).max()) for piece in pieces) + options.clearance_m
    margin = options.clearance_m + max(YAW_WEIGHT, reach) * options.resolution_m
    checker = FootprintChecker([inflate(piece, margin) for piece in pieces], problem.obstacles)
    start = np.array([*problem.T_w_init[:2, 3], yaw_of(problem.T_w_init[:3, :3])])
    goal = np.array([*problem.T_w_end[:2, 3], yaw_of(problem.T_w_end[:3, :3])])

    def blocking(pose: np.ndarray, grow: float) -> tuple[int, ...]:
        return _robots_blocking(pieces, problem.piece_robots, grow, problem.obstacles, pose)

    final_checker = FootprintChecker([inflate(piece, FINAL_MARGIN_M) for piece in pieces], problem.obstacles)
    initial = None
    hit = checker.hit(*start)
    if hit is not None:
        # a start beside a box (the team stands where IK put it, clear of it): leave in a straight
        # line to a departure pose with the full clearance, as a staging pose is reached at the goal
        departure = staging_pose(checker, final_checker, start, options.resolution_m)
        if departure is None:
            raise StageFailure("planning_stage2", f"the object's start pose collides with obstacle {hit} "
                                                  f"(footprint inflated by {margin:.2f} m for the robots, "
                                                  "and no departure pose within 1 m leaves it in a straight line)",
                               robots=blocking(start, margin))
        initial, start = start, departure
    if checker.hit(*goal) is None:
        return CarryEnds(checker, start, goal, None, initial)
    # a goal close to furniture (Align): plan to a staging pose
    staging = staging_pose(checker, final_checker, goal, options.resolution_m)
    if staging is not None:
        return CarryEnds(checker, start, staging, goal, initial)
    blocker = final_checker.hit(*goal)
    if blocker is not None:
        robots = blocking(goal, FINAL_MARGIN_M)
        whose = (f"robot {', '.join(map(str, robots))}'s base or arm" if robots
                 else "the object itself")
        raise StageFailure("planning_stage2", f"the object's goal pose collides with obstacle {blocker}: "
                                              f"{whose} would stand in it", robots=robots)
    raise StageFailure("planning_stage2", f"the object's goal pose is within the robots' clearance of "
                                          f"obstacle {checker.hit(*goal)}, and no staging pose within "
                                          "1 m reaches it in a straight line", robots=blocking(goal, margin))


def _robots_blocking(pieces: list[np.ndarray], piece_robots: Sequence[int | None] | None, grow: float,
                     obstacles: tuple[StaticBox, ...], pose: np.ndarray) -> tuple[int, ...]:
    """The robots whose pieces, grown by ``grow``, meet an obstacle at ``pose``; none when the
    object's own outline does (then no other grasp set can help) or the pieces have no owners."""
    if piece_robots is None:
        return ()
    owners = set()
    for piece, robot in zip(pieces, piece_robots, strict=True):
        if FootprintChecker([inflate(piece, grow)], obstacles).hit(*pose) is not None:
            if robot is None:
                return ()
            owners.add(robot)
    return tuple(sorted(owners))


def staging_pose(checker: FootprintChecker, final: FootprintChecker, goal: np.ndarray, resolution_m: float,
                 max_distance_m: float = 1.0) -> np.ndarray | None:
    """(x, y, yaw) nearest to ``goal`` (same yaw; 16 directions, 5 cm steps) that is clear with the
    robots' full clearance (``checker``), from where the carried outline reaches the goal in a
    straight line clear of everything by ``FINAL_MARGIN_M`` (``final``); None if there is none.

    A goal beside furniture (a chair set 10–20 cm from a table) is inside the clearance band the
    search keeps round the formation: the search plans to the staging pose and the last stretch
    is that straight, slow approach, as a person pushes a chair in. A start beside a box is left
    the same way, by the same straight line to a departure pose (``goal`` is then the start).
    """
    if final.hit(*goal) is not None:
        return None
    for distance in np.arange(0.05, max_distance_m + 1e-9, 0.05):
        for angle in np.linspace(0.0, 2 * np.pi, 16, endpoint=False):
            pose = goal + distance * np.array([np.cos(angle), np.sin(angle), 0.0])
            if checker.hit(*pose) is not None:
                continue
            steps = max(int(np.ceil(distance / resolution_m)), 1)
            if all(final.hit(*(pose + (goal - pose) * k / steps)) is None for k in range(steps + 1)):
                return pose
    return None


def move_length(poses: np.ndarray) -> float:
    """Length of a (K, 4, 4) pose sequence [m]: horizontal distance plus ``YAW_WEIGHT`` times turning."""
    xy = poses[:, :2, 3]
    yaw = np.unwrap([yaw_of(T[:3, :3]) for T in poses])
    return float(np.linalg.norm(np.diff(xy, axis=0), axis=1).sum() + YAW_WEIGHT * np.abs(np.diff(yaw)).sum())


def _plan_reduced(checker: FootprintChecker, start: np.ndarray, goal: np.ndarray, height: float,
                  options: ObjectPathOptions) -> np.ndarray:
    """(K, 3) (x, y, yaw) vertices of an SE(2) path, simplified (``height`` is implicit in SE(2))."""
    setup, info, a, b = se2_problem(lambda s: checker.hit(s.getX(), s.getY(), s.getYaw()) is None, start, goal,
                                    options.resolution_m, options.seed)
    path = _solve(setup, info, a, b, options)
    return np.array([[s.getX(), s.getY(), s.getYaw()] for s in (path.getState(k) for k in range(path.getStateCount()))])


def se2_problem(valid: Callable[[ob.State], bool], start: np.ndarray, goal: np.ndarray, resolution_m: float,
                seed: int) -> tuple[og.SimpleSetup, ob.SpaceInformation, ob.State, ob.State]:
    """An SE(2) planning problem over the room: (x, y, yaw) start and goal, the validity callable,
    collision checks every ``resolution_m`` of motion, OMPL seeded first (so it repeats)."""
    space = ob.SE2StateSpace()
    bounds = ob.RealVectorBounds(2)
    bounds.setLow(-ROOM_HALF)
    bounds.setHigh(ROOM_HALF)
    space.setBounds(bounds)
    seed_ompl(seed)
    setup = og.SimpleSetup(space)
    setup.setStateValidityChecker(valid)
    a, b = space.allocState(), space.allocState()
    for state, (x, y, yaw) in ((a, start), (b, goal)):
        state.setX(float(x))
        state.setY(float(y))
        state.setYaw(float(wrap_angle(yaw)))
    setup.setStartAndGoalStates(a, b)
    info = setup.getSpaceInformation()
    info.setStateValidityCheckingResolution(resolution_m / space.getMaximumExtent())
    return setup, info, a, b


class KeepLevel(ob.Constraint):
    """z = carry height, roll = pitch = 0 on the pose (x, y, z, roll, pitch, yaw); linear, so J is constant."""

    def __init__(self, height: float) -> None:
        super().__init__(6, 3)
        self.height = height

    def function(self, x: np.ndarray, out: np.ndarray) -> None:
        out[0] = x[2] - self.height
        out[1] = x[3]
        out[2] = x[4]

    def jacobian(self, x: np.ndarray, out: np.ndarray) -> None:
        out[:] = 0.0
        out[0, 2] = out[1, 3] = out[2, 4] = 1.0


def _plan_constrained(checker: FootprintChecker, start: np.ndarray, goal: np.ndarray, height: float,
                      options: ObjectPathOptions) -> np.ndarray:
    """(K, 3) (x, y, yaw) vertices of a path in the projected keep-level space, simplified."""
    yaw_goal = start[2] + wrap_angle(goal[2] - start[2])  # a RealVector yaw does not wrap: turn the short way
    ambient = ob.RealVectorStateSpace(6)
    bounds = ob.RealVectorBounds(6)
    limits = [(-ROOM_HALF, ROOM_HALF)] * 2 + [(height - 0.5, height + 0.5), (-1.0, 1.0), (-1.0, 1.0),
                                              (start[2] - 2 * np.pi, start[2] + 2 * np.pi)]
    for i, (low, high) in enumerate(limits):
        bounds.setLow(i, low)
        bounds.setHigh(i, high)
    ambient.setBounds(bounds)
    constraint = KeepLevel(height)
    space = ob.ProjectedStateSpace(ambient, constraint)
    space.setDelta(options.resolution_m)  # geodesic step, and so the spacing of collision checks
    seed_ompl(options.seed)
    info = ob.ConstrainedSpaceInformation(space)
    setup = og.SimpleSetup(info)
    setup.setStateValidityChecker(lambda s: checker.hit(s[0], s[1], s[5]) is None)
    a, b = space.allocState(), space.allocState()
    a.copy([start[0], start[1], height, 0.0, 0.0, start[2]])
    b.copy([goal[0], goal[1], height, 0.0, 0.0, yaw_goal])
    setup.setStartAndGoalStates(a, b)
    path = _solve(setup, info, a, b, options)  # ``constraint`` stays referenced here while OMPL uses it
    return np.array([[s[0], s[1], s[5]] for s in (path.getState(k) for k in range(path.getStateCount()))])


def _solve(setup: og.SimpleSetup, info: ob.SpaceInformation, start: ob.State, goal: ob.State,
           options: ObjectPathOptions) -> og.PathGeometric:
    """Straight motion when it is free, else RRT* within the budget; then shortcut and smoothed."""
    planner = (og.InformedRRTstar if options.planner == "informed_rrtstar" else og.RRTstar)(info)
    setup.setPlanner(planner)
    setup.setOptimizationObjective(ob.PathLengthOptimizationObjective(info))
    setup.setup()
    if info.checkMotion(start, goal):  # the geodesic is the shortest path: nothing to search for
        return og.PathGeometric(info, start, goal)
    deadline = time.perf_counter() + options.time_budget_s

    def done() -> bool:
        return planner.numIterations() >= options.iterations or time.perf_counter() > deadline

    setup.solve(ob.PlannerTerminationCondition(done))
    if not setup.haveExactSolutionPath():
        raise StageFailure("planning_stage2", f"no collision-free object path within the planning budget "
                                              f"({options.time_budget_s:.2f} s, {options.iterations} iterations "
                                              f"of {options.planner} in the {options.space} space)")
    path = setup.getSolutionPath()
    og.PathSimplifier(info).simplifyMax(path)
    return path


def _waypoints(states: np.ndarray, heights: tuple[float, float], step: float) -> np.ndarray:
    """(K, 4, 4) level poses every ``step`` along the (M, 3) polyline, z blended from start to goal height."""
    states = states.copy()
    states[:, 2] = states[0, 2] + np.concatenate([[0.0], np.cumsum(wrap_angle(np.diff(states[:, 2])))])
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(states[:, :2], axis=0), axis=1)
                                           + YAW_WEIGHT * np.abs(np.diff(states[:, 2])))])
    count = max(int(arc[-1] / step), 1)
    samples = np.linspace(0.0, arc[-1], count + 1)[1:]
    poses = []
    for s in samples:
        x, y, yaw = (np.interp(s, arc, states[:, i]) for i in range(3))
        fraction = s / arc[-1] if arc[-1] > 0 else 1.0
        z = (1 - fraction) * heights[0] + fraction * heights[1]
        poses.append(make_transform(rotation_about_z(yaw), np.array([x, y, z])))
    return np.array(poses)


def seed_ompl(seed: int) -> None:
    """Reset OMPL's seed generator, so the RNGs of the planner and samplers built next repeat.

    OMPL logs an error when reseeding after its first RNG exists (it cannot reseed those), but
    every search here builds fresh ones after this call: the log is silenced for it.
    """
    level = ou.getLogLevel()
    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    ou.RNG.setSeed(seed)
    ou.setLogLevel(level)


def wrap_angle(angle: np.ndarray | float) -> np.ndarray | float:
    return (np.asarray(angle) + np.pi) % (2 * np.pi) - np.pi
