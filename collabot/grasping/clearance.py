"""Whether an open two-finger gripper fits round a pinch: its boxes and the space its fingers sweep
while closing, checked against surface points for many approach directions at once.

The annotation of the training data, the analytic local sampler, LoGNet's candidates and the
validity checks all ask this question of the same gripper model, so it lives here, once, below
the data and grasping code that use it.
"""

from __future__ import annotations

import itertools

import numpy as np
import open3d as o3d
import trimesh
from scipy.spatial import cKDTree

from collabot.robots.gripper import GripperModel

_CONTACT_TOLERANCE = 0.002  # surface points this close to a contact plane belong to the grasped face


def sample_surface(mesh: trimesh.Trimesh, count: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """``count`` area-weighted surface points (count, 3) and their outward face normals (count, 3)."""
    areas = mesh.area_faces
    faces = rng.choice(len(areas), size=count, p=areas / areas.sum())
    u, v = rng.random(count), rng.random(count)
    flip = u + v > 1.0
    u[flip], v[flip] = 1.0 - u[flip], 1.0 - v[flip]
    corners = mesh.triangles[faces]
    points = corners[:, 0] + u[:, None] * (corners[:, 1] - corners[:, 0]) + v[:, None] * (corners[:, 2] - corners[:, 0])
    return points, mesh.face_normals[faces]


def plane_basis(axes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors (m, 3) spanning the plane perpendicular to each unit axis, right-handed with it."""
    helper = np.where(np.abs(axes[:, :1]) < 0.9, np.array([[1.0, 0.0, 0.0]]), np.array([[0.0, 1.0, 0.0]]))
    first = np.cross(axes, helper)
    first /= np.linalg.norm(first, axis=1, keepdims=True)
    return first, np.cross(axes, first)


def raycasting_scene(mesh: trimesh.Trimesh) -> o3d.t.geometry.RaycastingScene:
    """An open3d ray-casting scene of the mesh (used for antipodal rays and virtual depth views)."""
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.core.Tensor(np.asarray(mesh.vertices, dtype=np.float32)),
                        o3d.core.Tensor(np.asarray(mesh.faces, dtype=np.uint32)))
    return scene


def _finger_regions(gripper: GripperModel, half_widths: np.ndarray, margin: float) -> tuple[np.ndarray, np.ndarray]:
    """Per grasp (m,), lower and upper corners (m, 4, 3) of the two open fingers and their closing sweeps.

    The sweeps run from each contact (plus a tolerance) out to the open stroke. Boxes grow by
    ``margin`` along x and z only: along y they start at the grasped faces, which growing would hit.
    """
    m = len(half_widths)
    (f1_lo, f1_up), (f2_lo, f2_up) = gripper.boxes()[:2]
    grow = np.array([margin, 0.0, margin])
    lower = np.empty((m, 4, 3))
    upper = np.empty((m, 4, 3))
    lower[:, 0], upper[:, 0] = f1_lo - grow, f1_up + grow
    lower[:, 1], upper[:, 1] = f2_lo - grow, f2_up + grow
    inner = half_widths + _CONTACT_TOLERANCE  # an empty sweep (inner ≥ stroke / 2) contains no point
    x_lo, x_up = -gripper.finger_length - margin, gripper.finger_tip_extent + margin
    z = gripper.finger_half_depth + margin
    lower[:, 2] = np.column_stack([np.full(m, x_lo), inner, np.full(m, -z)])
    upper[:, 2] = np.column_stack([np.full(m, x_up), np.full(m, gripper.stroke / 2), np.full(m, z)])
    lower[:, 3] = np.column_stack([np.full(m, x_lo), np.full(m, -gripper.stroke / 2), np.full(m, -z)])
    upper[:, 3] = np.column_stack([np.full(m, x_up), -inner, np.full(m, z)])
    return lower, upper


def _reach(lower: np.ndarray, upper: np.ndarray) -> float:
    """Largest distance from the grasp centre to a corner of any box (lower, upper of shape (..., 3))."""
    corners = np.abs(np.stack([lower, upper])).max(axis=0)
    return float(np.max(np.linalg.norm(corners.reshape(-1, 3), axis=1)))


def _blocked(points: np.ndarray, neighbours: list, owners: np.ndarray, centers: np.ndarray,
             frames: tuple[np.ndarray, np.ndarray, np.ndarray], lower: np.ndarray, upper: np.ndarray,
             cos_t: np.ndarray, sin_t: np.ndarray, sweeps: tuple[int, ...] = (), face_slope: float = 0.0,
             ) -> np.ndarray:
    """(m, A): whether any neighbour point of grasp ``owners[k]`` lies in one of its boxes at approach angle a.

    In the ``sweeps`` boxes a point counts only beyond the grasped face: a face may tilt by up to
    the friction cone (slope μ) against the closing line, so at in-plane distance ρ from the contact
    its points lie up to μ ρ further out and are where the finger lands, not an obstacle.

    All grasps of a chunk are tested at once on a flat array of (point, grasp) rows, so the cost is
    numpy work on the points rather than Python work per grasp.
    """
    y, a0, b0 = frames
    blocked = np.zeros((len(owners), len(cos_t)), dtype=bool)
    lengths = np.fromiter((len(neighbours[k]) for k in range(len(owners))), dtype=np.int64, count=len(owners))
    if lengths.sum() == 0:
        return blocked
    row = np.repeat(np.arange(len(owners)), lengths)
    index = np.fromiter(itertools.chain.from_iterable(neighbours), dtype=np.int64, count=int(lengths.sum()))
    grasp = owners[row]
    rel = points[index] - centers[grasp]
    py = np.einsum("ij,ij->i", rel, y[grasp])
    # cheap 1-D slab test first: |y| between the boxes' nearest and farthest reach from the closing plane
    straddle = (lower[:, :, 1] < 0.0) & (upper[:, :, 1] > 0.0)
    nearest = np.where(straddle, 0.0, np.minimum(np.abs(lower[:, :, 1]), np.abs(upper[:, :, 1]))).min(axis=1)
    farthest = np.maximum(np.abs(lower[:, :, 1]), np.abs(upper[:, :, 1])).max(axis=1)
    keep = (np.abs(py) > nearest[row]) & (np.abs(py) < farthest[row])
    rel, grasp, row, py = rel[keep], grasp[keep], row[keep], py[keep]
    if len(rel) == 0:
        return blocked
    lo, up = lower[row], upper[row]
    in_y = (py[:, None] > lo[:, :, 1]) & (py[:, None] < up[:, :, 1])  # (P, R)
    xa = np.einsum("ij,ij->i", rel, a0[grasp])
    xb = np.einsum("ij,ij->i", rel, b0[grasp])
    # x = cos θ a₀ + sin θ b₀ and z = x × y = −cos θ b₀ + sin θ a₀ (a₀, b₀, y orthonormal, b₀ = y × a₀)
    px = np.outer(xa, cos_t) + np.outer(xb, sin_t)  # (P, A)
    pz = np.outer(xa, sin_t) - np.outer(xb, cos_t)
    inside = np.zeros(px.shape, dtype=bool)
    for r in range(lo.shape[1]):
        box = in_y[:, r, None] & (px > lo[:, r, 0, None]) & (px < up[:, r, 0, None]) \
            & (pz > lo[:, r, 2, None]) & (pz < up[:, r, 2, None])
        if r in sweeps:
            face = np.minimum(np.abs(lo[:, r, 1]), np.abs(up[:, r, 1]))
            box &= np.abs(py)[:, None] > face[:, None] + face_slope * np.hypot(px, pz)
        inside |= box
    starts = np.flatnonzero(np.r_[True, row[1:] != row[:-1]])
    blocked[row[starts]] = np.logical_or.reduceat(inside, starts, axis=0)
    return blocked


def _thin(points: np.ndarray, spacing: float) -> np.ndarray:
    """One point per ``spacing`` voxel (the first drawn), which bounds the gaps random sampling leaves."""
    cells = np.floor(points / spacing).astype(np.int64)
    keys = (cells[:, 0] * 73856093) ^ (cells[:, 1] * 19349663) ^ (cells[:, 2] * 83492791)  # spatial hash
    _, first = np.unique(keys, return_index=True)
    return points[np.sort(first)]


class GripperClearance:
    """Checks an open gripper and its closing fingers against surface points of one mesh.

    The surface is sampled densely and then thinned to one point per ``spacing`` voxel, which
    bounds the gaps between points (random sampling alone leaves holes a palm corner slips
    through). Boxes are inflated by ``margin`` (default half the spacing; the fingers only along x
    and z, since along y they start at the grasped faces), so a surface crossing a box between two
    points is still caught; annotation thereby errs on the side of rejecting a grasp.
    """

    def __init__(self, mesh: trimesh.Trimesh, spacing: float, gripper: GripperModel, rng: np.random.Generator,
                 margin: float | None = None, face_slope: float = 0.5):
        dense = int(np.clip(4.0 * mesh.area / spacing**2, 8000, 1_600_000))
        points, _ = sample_surface(mesh, dense, rng)
        self._setup(points, spacing, gripper, margin, face_slope)

    @classmethod
    def from_points(cls, points: np.ndarray, spacing: float, gripper: GripperModel, rng: np.random.Generator,
                    margin: float | None = None, face_slope: float = 0.5) -> GripperClearance:
        """The same check against a point cloud (e.g. a camera crop) instead of a mesh's surface."""
        clearance = cls.__new__(cls)
        clearance._setup(np.asarray(points, dtype=float), spacing, gripper, margin, face_slope)
        return clearance

    def _setup(self, points: np.ndarray, spacing: float, gripper: GripperModel, margin: float | None,
               face_slope: float) -> None:
        self.gripper = gripper
        self.face_slope = face_slope  # μ: how far a grasped face may tilt into the finger sweeps
        self.margin = spacing / 2.0 if margin is None else margin
        self.points = _thin(points, spacing)
        self.tree = cKDTree(self.points)
        self.mid = _thin(points, 2.0 * spacing)  # the palm is big: half the density, twice the margin
        self.mid_tree = cKDTree(self.mid)
        self.coarse = _thin(points, 4.0 * spacing)
        self.coarse_tree = cKDTree(self.coarse)
        self.palm = gripper.boxes()[2]

    def free_angles(self, contacts: np.ndarray, num_angles: int) -> tuple[np.ndarray, np.ndarray]:
        """For contact pairs (m, 2, 3): closing axes y (m, 3) and a (m, A) mask of collision-free approaches.

        Approach at angle θ_a = 2π a / A is x = cos θ a₀ + sin θ b₀, with (a₀, b₀) = ``plane_basis(y)``.
        """
        centers = contacts.mean(axis=1)
        y = contacts[:, 0] - contacts[:, 1]
        widths = np.linalg.norm(y, axis=1)
        y /= widths[:, None]
        theta = 2.0 * np.pi * np.arange(num_angles) / num_angles
        blocked = self.blocked(centers, (y, *plane_basis(y)), widths / 2, np.cos(theta), np.sin(theta))
        return y, ~blocked

    def collides(self, transforms: np.ndarray, half_widths: np.ndarray) -> np.ndarray:
        """(m,) whether gripper poses (m, 4, 4), closed to ``half_widths`` (m,), touch the surface anywhere else."""
        x, y = transforms[:, :3, 0], transforms[:, :3, 1]
        frames = (y, x, np.cross(y, x))  # θ = 0 of the basis (a₀, b₀) = (x, y × x) is the pose's own approach
        return self.blocked(transforms[:, :3, 3], frames, half_widths, np.ones(1), np.zeros(1))[:, 0]

    def blocked(self, centers: np.ndarray, frames: tuple[np.ndarray, np.ndarray, np.ndarray],
                half_widths: np.ndarray, cos_t: np.ndarray, sin_t: np.ndarray, chunk: int = 64) -> np.ndarray:
        """(m, A): whether the gripper at each centre, closing axis y and approach angle collides.

        Fingers are tested first; the palm (a larger neighbourhood) only where the fingers passed.
        """
        lower, upper = _finger_regions(self.gripper, half_widths, self.margin)
        finger_reach = _reach(*_finger_regions(self.gripper, np.zeros(1), self.margin))
        palm_lower, palm_upper = self.palm[0][None, None], self.palm[1][None, None]
        blocked = np.zeros((len(centers), len(cos_t)), dtype=bool)
        for start in range(0, len(centers), chunk):
            owners = np.arange(start, min(start + chunk, len(centers)))
            near = self.tree.query_ball_point(centers[owners], finger_reach, return_sorted=False)
            blocked[owners] = _blocked(self.points, near, owners, centers, frames, lower[owners], upper[owners],
                                       cos_t, sin_t, sweeps=(2, 3), face_slope=self.face_slope)
            # The palm: real surface points inside the exact box reject for sure, so a coarse pass
            # discards most grasps cheaply; survivors are checked at half the finger density against
            # the box grown by twice the margin (an approach clearance for the gripper body).
            palm_passes = ((self.coarse, self.coarse_tree, 0.0), (self.mid, self.mid_tree, 2 * self.margin))
            for points, tree, grow in palm_passes:
                open_ = owners[~blocked[owners].all(axis=1)]
                if len(open_) == 0:
                    break
                box_lower = np.broadcast_to(palm_lower - grow, (len(open_), 1, 3))
                box_upper = np.broadcast_to(palm_upper + grow, (len(open_), 1, 3))
                near = tree.query_ball_point(centers[open_], _reach(box_lower[:1], box_upper[:1]),
                                             return_sorted=False)
                blocked[open_] |= _blocked(points, near, open_, centers, frames, box_lower, box_upper, cos_t, sin_t)
        return blocked


def most_open_angle(free: np.ndarray) -> int:
    """Index of the middle of the longest circular run of free approach angles (ties: the first run).

    The approach with the most clearance on both sides: unique for a given local geometry, so the
    label a network learns is not a random pick among equally free approaches.
    """
    count = len(free)
    if free.all():
        return 0
    start = int(np.flatnonzero(~free)[0]) + 1  # begin the scan just after a blocked angle
    best, best_length, run_start, length = 0, 0, None, 0
    for step in range(count):
        index = (start + step) % count
        if free[index]:
            run_start = index if length == 0 else run_start
            length += 1
            if length > best_length:
                best, best_length = run_start, length
        else:
            length = 0
    return (best + (best_length - 1) // 2) % count


def grasp_frames(contacts: np.ndarray, y: np.ndarray, free: np.ndarray) -> np.ndarray:
    """Gripper poses (m, 4, 4) for contact pairs, each at its most open free approach (``most_open_angle``).

    ``y`` and ``free`` are ``GripperClearance.free_angles``'s output; every row of ``free`` must
    have a free angle.
    """
    theta = 2.0 * np.pi / free.shape[1]
    angle_index = np.array([most_open_angle(row) for row in free], dtype=np.int64)
    a0, b0 = plane_basis(y)
    approach = np.cos(theta * angle_index)[:, None] * a0 + np.sin(theta * angle_index)[:, None] * b0
    return _grasp_transforms(contacts, y, approach)


def _grasp_transforms(contacts: np.ndarray, y: np.ndarray, approach: np.ndarray) -> np.ndarray:
    transforms = np.tile(np.eye(4), (len(contacts), 1, 1))
    transforms[:, :3, 0] = approach
    transforms[:, :3, 1] = y
    transforms[:, :3, 2] = np.cross(approach, y)
    transforms[:, :3, 3] = contacts.mean(axis=1)
    return transforms
