"""Pinches across thin edges of any shape: crate walls, shelf sides and boards, chair backs, legs.

The rim sampler (``candidates``) knows one kind of edge, a flat top's rim. Furniture offers many
more: the top of a crate's wall, the front edge of a bookcase's side or shelf, the top of a chair's
back, a leg. All are a board or bar thinner than the open gripper whose end stands out, with free
space on both faces where the fingers go.

The fused cloud's normals are estimated over 6 cm and blur across a 2 cm board, so edges are found
by position alone. For each of five directions e (up, and the object frame's four horizontal
axes) the cloud becomes a height map along e on a grid of the fusion's voxel size in the plane
normal to e, with holes in seen faces closed. A thin edge is a run of cells across one grid axis
at the edge's height (within a voxel's tolerance), at most the stroke less a margin wide; on both
sides the map is lower in the next cell and at least ``DROP_M`` lower (or empty) in the one
after, and the run continues along the other axis. The pinch approaches along −e and closes
across the run; the contacts' normals are the board's faces (± the closing axis), and the open
gripper must collide with no point of the cloud.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from collabot.geometry import make_transform, rotation_from_approach_closing
from collabot.robots.gripper import GripperModel

CELL_M = 0.01  # the fusion's voxel: one cloud point per cell of a seen surface
LEVEL_TOL_M = 0.012  # cells of one edge lie within this height of each other (a voxel and noise)
DROP_M = 0.03  # beside the edge the map lies at least this far below it: room for the fingers
WIDTH_MARGIN_M = 0.02  # an edge is at most the stroke less this wide (the fingers' clearance)
MIN_RUN_CELLS = 5  # an edge continues over at least this many cells (not a hole in a face, a post or noise)
HOLE_NEIGHBOURS = 13  # of the 24 cells around a cell, that agree on a face's height around a hole
PLATE_SUPPORT_M = 0.01  # the cloud must show material this close to the pinch's centre line
FLOOR_CLEARANCE_M = 0.01  # between the open gripper and the floor
# (e, in-plane axes) in the object frame: up first, then the four horizontal faces
DIRECTIONS = (
    (np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])),
    (np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.0, 1.0])),
    (np.array([-1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.0, 1.0])),
    (np.array([0.0, 1.0, 0.0]), np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0])),
    (np.array([0.0, -1.0, 0.0]), np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0])),
)


@dataclass(frozen=True)
class EdgeSite:
    """A pinch across a thin edge, in the cloud's frame.

    Attributes:
        center: (3,) grasp origin, ``finger_depth`` inside the edge.
        approach: (3,) unit, −e.
        closing: (3,) unit, across the edge.
        width: the edge's thickness [m] (whole cells).
        margin: distance [m] along the edge to its nearest end.
    """

    center: np.ndarray
    approach: np.ndarray
    closing: np.ndarray
    width: float
    margin: float


def edge_sites(points: np.ndarray, gripper: GripperModel, spacing: float, finger_depth: float) -> list[EdgeSite]:
    """Every thin edge the cloud (object frame, z up) shows, sampled every ``spacing`` [m] along it."""
    max_cells = int((gripper.stroke - WIDTH_MARGIN_M) / CELL_M)
    sites: list[EdgeSite] = []
    for e, a, b in DIRECTIONS:
        heights, origin = _height_map(points, e, a, b)
        for axis in (0, 1):
            closing = (a, b)[axis]
            offset, width, margin = _ridges(heights, axis, max_cells)
            taken: set[tuple[int, ...]] = set()
            for i, j in zip(*np.nonzero(width), strict=True):
                cell = np.array([i, j], dtype=float)
                cell[axis] += offset[i, j]
                in_plane = origin + (cell + 0.5) * CELL_M
                top = in_plane[0] * a + in_plane[1] * b + heights[i, j] * e
                center = top - finger_depth * e
                key = tuple(np.floor(center / spacing).astype(int))
                if key in taken:
                    continue
                taken.add(key)
                sites.append(EdgeSite(center, -e, closing.copy(), float(width[i, j] * CELL_M),
                                      float(margin[i, j] * CELL_M)))
    return sites


def _height_map(points: np.ndarray, e: np.ndarray, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(na, nb) highest position along ``e`` per cell of the (a, b) plane (NaN where empty), and the
    grid's origin in (a, b) coordinates."""
    uv = np.column_stack([points @ a, points @ b])
    origin = uv.min(axis=0) - CELL_M
    cells = np.floor((uv - origin) / CELL_M).astype(np.int64)
    shape = tuple(cells.max(axis=0) + 2)
    heights = np.full(shape, -np.inf)
    np.maximum.at(heights, (cells[:, 0], cells[:, 1]), points @ e)
    heights[np.isneginf(heights)] = np.nan
    return _fill_holes(heights), origin


def _fill_holes(heights: np.ndarray) -> np.ndarray:
    """The map with holes in seen faces closed: a cell that is empty, or lower than its surroundings
    (a face's missed voxel shows what lies behind it), takes the median of the 5 × 5 cells around
    it when at least ``HOLE_NEIGHBOURS`` of their 24 agree within the level tolerance. Grazing views
    leave gaps up to two rows wide across a top; beside a thin edge at most two columns of the
    window are the edge's (ten cells), so the room for the fingers stays open."""
    ring = np.stack([_shift(_shift(heights, di, 0), dj, 1)
                     for di in range(-2, 3) for dj in range(-2, 3) if (di, dj) != (0, 0)])
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN neighbourhoods
        median = np.nanmedian(ring, axis=0)
        agree = np.sum(np.abs(ring - median) <= LEVEL_TOL_M, axis=0)
        hole = (np.isnan(heights) | (heights < median - LEVEL_TOL_M)) & (agree >= HOLE_NEIGHBOURS)
    return np.where(hole, median, heights)


def _ridges(heights: np.ndarray, axis: int, max_cells: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per cell at the centre of a thin edge running across ``axis``: the centre's offset [cells]
    along ``axis``, the edge's width [cells] (0 elsewhere) and the run's distance to its nearer end."""
    steps = max_cells + 2
    level, below, low = {}, {}, {}
    for d in range(-steps, steps + 1):
        if d == 0:
            continue
        shifted = _shift(heights, d, axis)
        with np.errstate(invalid="ignore"):
            level[d] = np.abs(shifted - heights) <= LEVEL_TOL_M
            below[d] = np.isnan(shifted) | (shifted < heights - LEVEL_TOL_M)
            low[d] = np.isnan(shifted) | (shifted < heights - DROP_M)
    runs = {}
    for sign in (1, -1):
        run = np.zeros(heights.shape, dtype=np.int64)
        going = np.ones(heights.shape, dtype=bool)
        for d in range(1, max_cells + 1):
            going &= level[sign * d]
            run += going
        runs[sign] = run
    width = runs[1] + runs[-1] + 1
    ends_low = np.ones(heights.shape, dtype=bool)
    for sign in (1, -1):  # a face just past the edge (a board's underside, noise), then room for a finger
        ends_low &= _pick(below, sign * (runs[sign] + 1), sign, steps)
        ends_low &= _pick(low, sign * (runs[sign] + 2), sign, steps)
    centred = (runs[1] >= runs[-1]) & (runs[1] - runs[-1] <= 1)
    ridge = ~np.isnan(heights) & ends_low & centred & (width <= max_cells)
    # an edge continues along the other axis: the centre may step one cell across between neighbours
    spread = ridge | _shift(ridge, 1, axis) | _shift(ridge, -1, axis)
    other = 1 - axis
    before = _run_length(spread, other, -1)
    after = _run_length(spread, other, 1)
    ridge &= before + after + 1 >= MIN_RUN_CELLS
    offset = (runs[1] - runs[-1]) / 2.0
    return np.where(ridge, offset, 0.0), np.where(ridge, width, 0), np.minimum(before, after) + 0.5


def _pick(masks: dict[int, np.ndarray], offsets: np.ndarray, sign: int, steps: int) -> np.ndarray:
    """masks[offsets[i, j]][i, j] per cell (offsets beyond the computed range count as low)."""
    out = np.ones(offsets.shape, dtype=bool)
    for d in range(1, steps + 1):
        at = offsets == sign * d
        out[at] = masks[sign * d][at]
    return out


def _shift(grid: np.ndarray, d: int, axis: int) -> np.ndarray:
    """grid[i + d] along ``axis`` (NaN, or False for masks, beyond the border)."""
    fill = False if grid.dtype == bool else np.nan
    out = np.full(grid.shape, fill, dtype=grid.dtype)
    src = [slice(None)] * 2
    dst = [slice(None)] * 2
    n = grid.shape[axis]
    if abs(d) >= n:
        return out
    src[axis] = slice(max(d, 0), n + min(d, 0))
    dst[axis] = slice(max(-d, 0), n + min(-d, 0))
    out[tuple(dst)] = grid[tuple(src)]
    return out


def _run_length(mask: np.ndarray, axis: int, sign: int) -> np.ndarray:
    """Consecutive true cells after each cell in direction ``sign`` along ``axis``."""
    run = np.zeros(mask.shape, dtype=np.int64)
    going = np.ones(mask.shape, dtype=bool)
    for d in range(1, mask.shape[axis]):
        going &= _shift(mask, sign * d, axis)
        if not going.any():
            break
        run += going
    return run


def strip_pinch(center: np.ndarray, approach: np.ndarray, closing: np.ndarray, width: float, points: np.ndarray,
                gripper: GripperModel) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """Grasp pose, contacts and inward normals if the pinch across a thin edge at ``center`` is valid:
    the cloud shows material between the fingers on the pinch's centre line, none inside the open
    gripper, and the gripper stays ``FLOOR_CLEARANCE_M`` above the floor (the plane of the cloud's
    lowest point: the object stands on it, and the segmented cloud does not show it). The
    contacts' normals are the edge's faces, ± ``closing`` (the cloud's are blurred there)."""
    if width >= gripper.stroke:
        return None
    R = rotation_from_approach_closing(approach, closing)
    corners = np.array([[(lo, hi)[k >> i & 1][i] for i in range(3)] for lo, hi in gripper.boxes() for k in range(8)])
    if np.min(corners @ R.T[:, 2] + center[2]) < points[:, 2].min() + FLOOR_CLEARANCE_M:
        return None
    local = (points - center) @ R
    between = (np.abs(local[:, 1]) <= width / 2 + PLATE_SUPPORT_M) & (np.abs(local[:, 2]) <= PLATE_SUPPORT_M) & \
              (local[:, 0] >= -gripper.finger_length) & (local[:, 0] <= gripper.finger_tip_extent)
    if not np.any(between) or gripper.collides(local):
        return None
    y = R[:, 1]
    contacts = np.array([center + 0.5 * width * y, center - 0.5 * width * y])
    return make_transform(R, center), contacts, np.array([-y, y])


def finger_sweeps(center: np.ndarray, approach: np.ndarray, closing: np.ndarray, width: float, finger_depth: float,
                  gripper: GripperModel, spacing: float = 0.005) -> tuple[np.ndarray, np.ndarray]:
    """(M, 3) samples of the space each finger sweeps past the edge as it closes: from the open
    finger to the board's face, from the edge (``finger_depth`` before the grasp origin) to the tip."""
    R = rotation_from_approach_closing(approach, closing)
    xs = np.arange(-finger_depth, gripper.finger_tip_extent + 1e-9, spacing)
    ys = np.arange(width / 2 + 0.003, gripper.stroke / 2 + gripper.finger_thickness + 1e-9, spacing)
    zs = np.arange(-gripper.finger_half_depth, gripper.finger_half_depth + 1e-9, spacing)
    grid = np.stack(np.meshgrid(xs, ys, zs, indexing="ij"), axis=-1).reshape(-1, 3)
    mirrored = grid * np.array([1.0, -1.0, 1.0])
    return grid @ R.T + center, mirrored @ R.T + center
