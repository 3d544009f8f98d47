"""Stage 1 base routes: shortest collision-free paths of a base footprint on the floor.

A* on a 5 cm grid (8-connected, Euclidean heuristic) for the footprint's centre, treated as a
disc that covers the base and the stowed arm, among the object's footprint, the other robots
(discs) and the room's walls; then shortcut by line of sight. Deterministic: the same scene
always gives the same route, alone or in a batch.
"""

from __future__ import annotations

import heapq
import itertools
from dataclasses import dataclass

import numpy as np

from collabot.errors import StageFailure
from collabot.robots.assembly import BASE_FOOTPRINT_RADIUS_M

GRID_STEP = 0.05  # [m]
FOOTPRINT_RADIUS = BASE_FOOTPRINT_RADIUS_M  # [m] the base's disc round its yaw pivot
CLEARANCE = 0.05  # [m] extra margin to every obstacle
ROOM_HALF = 4.0  # [m] half side of the room (walls on its boundary)


@dataclass(frozen=True)
class FloorObstacles:
    """Obstacles on the floor plane.

    Attributes:
        boxes: (B, 5) rectangles as (cx, cy, half_x, half_y, yaw) [m, rad].
        discs: (D, 3) discs as (cx, cy, radius) [m].
        names: what each box, then each disc, is ("the object", "obstacle0", "robot 1"), for the
            failure messages; unnamed ones are "box k" / "disc k".
    """

    boxes: np.ndarray
    discs: np.ndarray
    names: tuple[str, ...] = ()

    def clearance(self, points: np.ndarray) -> np.ndarray:
        """(M,) distance [m] from each (M, 2) point to the nearest obstacle or wall (negative inside)."""
        return self._distances(points).min(axis=1)

    def nearest(self, point: np.ndarray) -> tuple[float, str]:
        """Clearance [m] of one (2,) point and the name of what it is nearest to (``the wall`` too)."""
        distances = self._distances(np.reshape(point, (1, 2)))[0]
        k = int(np.argmin(distances))
        if k == 0:
            return float(distances[0]), "the wall"
        names = self.names or tuple([f"box {j}" for j in range(len(self.boxes))]
                                    + [f"disc {j}" for j in range(len(self.discs))])
        return float(distances[k]), names[k - 1]

    def _distances(self, points: np.ndarray) -> np.ndarray:
        """(M, 1 + B + D) distance of each point to the walls, each box and each disc."""
        columns = [ROOM_HALF - np.max(np.abs(points), axis=1)]
        for cx, cy, hx, hy, yaw in self.boxes:
            c, s = np.cos(yaw), np.sin(yaw)
            local = (points - [cx, cy]) @ np.array([[c, -s], [s, c]])
            outside = np.maximum(np.abs(local) - [hx, hy], 0.0)
            inside = np.minimum(np.max(np.abs(local) - [hx, hy], axis=1), 0.0)
            columns.append(np.linalg.norm(outside, axis=1) + inside)
        for cx, cy, r in self.discs:
            columns.append(np.linalg.norm(points - [cx, cy], axis=1) - r)
        return np.column_stack(columns)


def plan_floor_route(start: np.ndarray, goal: np.ndarray, obstacles: FloorObstacles,
                     radius: float = FOOTPRINT_RADIUS) -> np.ndarray:
    """(K, 2) route of the footprint centre from ``start`` to ``goal`` [m], shortcut and resampled.

    Raises:
        StageFailure: ``planning_stage1`` if the goal is blocked or unreachable.
    """
    needed = radius + CLEARANCE
    clearance, nearest = obstacles.nearest(goal)
    if clearance < needed:
        raise StageFailure("planning_stage1", f"the base's goal position is blocked by {nearest} (clearance "
                                              f"{clearance:.2f} m < {needed:.2f} m)")
    cells = int(np.ceil(2 * ROOM_HALF / GRID_STEP)) + 1
    axis = -ROOM_HALF + GRID_STEP * np.arange(cells)
    xx, yy = np.meshgrid(axis, axis, indexing="ij")
    free = (obstacles.clearance(np.column_stack([xx.ravel(), yy.ravel()])) >= needed).reshape(cells, cells)
    # a start closer to an obstacle than the clearance (bases start 0.8 m apart) may still drive
    # out: near the start, cells only need the start's own clearance
    start_clearance = float(obstacles.clearance(start[None])[0])
    near = np.hypot(xx - start[0], yy - start[1]) < 0.5
    relaxed = (obstacles.clearance(np.column_stack([xx.ravel(), yy.ravel()])) >= min(needed, start_clearance) - 1e-3)
    free |= near & relaxed.reshape(cells, cells)
    s, g = _cell(start, cells), _cell(goal, cells)
    free[s] = True
    path = _astar(free, s, g)
    if path is None:
        raise StageFailure("planning_stage1", "no collision-free base route to the grasp position")
    points = np.array([[axis[i], axis[j]] for i, j in path])
    points[0], points[-1] = start, goal
    return _resample(_shortcut(points, obstacles, needed), GRID_STEP * 2)


def _cell(p: np.ndarray, cells: int) -> tuple[int, int]:
    i = np.clip(np.round((p + ROOM_HALF) / GRID_STEP).astype(int), 0, cells - 1)
    return int(i[0]), int(i[1])


def _astar(free: np.ndarray, start: tuple[int, int], goal: tuple[int, int]) -> list[tuple[int, int]] | None:
    moves = [(dx, dy, float(np.hypot(dx, dy))) for dx in (-1, 0, 1) for dy in (-1, 0, 1) if dx or dy]
    best = {start: 0.0}
    parent: dict[tuple[int, int], tuple[int, int]] = {}
    frontier = [(0.0, 0.0, start)]
    n = free.shape[0]
    while frontier:
        _, cost, node = heapq.heappop(frontier)
        if node == goal:
            path = [node]
            while node in parent:
                node = parent[node]
                path.append(node)
            return path[::-1]
        if cost > best[node]:
            continue
        for dx, dy, step in moves:
            nxt = (node[0] + dx, node[1] + dy)
            if not (0 <= nxt[0] < n and 0 <= nxt[1] < n) or not free[nxt]:
                continue
            new = cost + step
            if new < best.get(nxt, np.inf):
                best[nxt] = new
                parent[nxt] = node
                heuristic = float(np.hypot(goal[0] - nxt[0], goal[1] - nxt[1]))
                heapq.heappush(frontier, (new + heuristic, new, nxt))
    return None


def _visible(a: np.ndarray, b: np.ndarray, obstacles: FloorObstacles, needed: float) -> bool:
    count = max(int(np.linalg.norm(b - a) / (GRID_STEP / 2)), 1)
    samples = a + np.linspace(0.0, 1.0, count + 1)[:, None] * (b - a)
    return bool(np.all(obstacles.clearance(samples[1:]) >= needed - 1e-9))


def _shortcut(points: np.ndarray, obstacles: FloorObstacles, needed: float) -> np.ndarray:
    """Greedy line-of-sight shortcutting: from each kept point, jump to the farthest visible one."""
    kept = [0]
    while kept[-1] < len(points) - 1:
        i = kept[-1]
        j = len(points) - 1
        while j > i + 1 and not _visible(points[i], points[j], obstacles, needed):
            j -= 1
        kept.append(j)
    return points[kept]


def _resample(points: np.ndarray, step: float) -> np.ndarray:
    out = [points[0]]
    for a, b in itertools.pairwise(points):
        count = max(int(np.ceil(np.linalg.norm(b - a) / step)), 1)
        out.extend(a + (b - a) * s for s in np.linspace(0.0, 1.0, count + 1)[1:])
    return np.array(out)
