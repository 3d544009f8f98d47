"""Local samples as the paper's Eq. (3): partial views of an object and crops around its grasps.

For view j the object is turned by a uniformly random rotation R_j and seen by a fixed pinhole
camera (OpenCV convention: z forward, x right, y down) placed so the whole object fits the image.
The depth image is ray cast on the mesh, giving the view cloud P_cam_j in the object frame. A grasp
is *visible* when enough of its contacts lie within ``visibility_distance_m`` of that cloud. For a
visible grasp, the reference point p is one of its seen contacts plus a uniform offset in
[−δ, δ]³; the crop is {x ∈ P_cam_j : ‖x − p‖∞ < r} (the cube is axis-aligned in the object frame,
as in the paper), translated so p is the origin, rotated into the camera frame and resampled to a
fixed number of points. Targets, all in the camera frame: t = grasp centre − p, v = approach, α
the in-plane angle of ``collabot.geometry.grasp_frame``, plus the width.

Which grasp a sample teaches (``target``). The paper's rule, ``source``, teaches the grasp p was
drawn from; but an edge carries many grasps a few centimetres apart, so near-identical crops teach
different closing axes and approaches, and a regression to their mean is no grasp at all (the
approach error median was 37° on the test split). ``nearest`` teaches instead the visible grasp
whose seen contact lies nearest p, ties between grasps on one contact broken toward the approach
along the view ray (``target_approach_weight_m`` metres per unit of 1 − v · ray): a function of p
and the view, so that the crops around one point agree on one target.

``crop_mode: whole`` keeps the entire view instead of the cube (still centred on p): the input a
tabletop grasp network gets when it is handed a large object, the baseline the paper argues against.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import open3d as o3d
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from collabot.data.grasp_set import GraspSet
from collabot.data.options import SampleOptions
from collabot.data.resampling import resample_indices
from collabot.geometry import invert_transform
from collabot.geometry.grasp_frame import approach_angle_from_rotation


@dataclass(frozen=True)
class ViewSamples:
    """The samples of one view of one object (S samples; S may be 0).

    Attributes:
        points: (S, n, 3) float32 crops in the camera frame, centred on the reference point [m].
        translation: (S, 3) grasp centre relative to the reference point, camera frame [m].
        approach: (S, 3) unit approach vectors, camera frame.
        angle: (S,) in-plane angles in [0, π) [rad].
        width: (S,) grasp widths [m].
        reference: (S, 3) reference points in the camera frame [m].
        grasp_index: (S,) index of the grasp in the object's GraspSet.
        crop_size: (S,) points in the crop before resampling.
        T_cam_obj: (4, 4) object pose in the camera frame (the view's extrinsics).
        view_points: number of points the view saw on the object.
        visible_grasps: number of grasps visible in the view.
    """

    points: np.ndarray
    translation: np.ndarray
    approach: np.ndarray
    angle: np.ndarray
    width: np.ndarray
    reference: np.ndarray
    grasp_index: np.ndarray
    crop_size: np.ndarray
    T_cam_obj: np.ndarray
    view_points: int
    visible_grasps: int

    def __len__(self) -> int:
        return len(self.angle)


def view_pose(vertices: np.ndarray, rotation: np.ndarray, fovy_deg: float, aspect: float) -> np.ndarray:
    """T_cam_obj: the object turned by ``rotation`` about its bounding-sphere centre, framed by the camera."""
    center = 0.5 * (vertices.min(axis=0) + vertices.max(axis=0))
    radius = float(np.max(np.linalg.norm(vertices - center, axis=1)))
    half_fov = np.radians(fovy_deg) / 2.0 * min(1.0, aspect)
    distance = 1.05 * radius / np.sin(half_fov)
    T = np.eye(4)
    T[:3, :3] = rotation
    T[:3, 3] = np.array([0.0, 0.0, distance]) - rotation @ center
    return T


def intrinsics(width: int, height: int, fovy_deg: float) -> np.ndarray:
    """(3, 3) pinhole matrix with square pixels and the principal point at the image centre."""
    f = 0.5 * height / np.tan(np.radians(fovy_deg) / 2.0)
    return np.array([[f, 0.0, width / 2.0], [0.0, f, height / 2.0], [0.0, 0.0, 1.0]])


def render_view_cloud(scene: o3d.t.geometry.RaycastingScene, T_cam_obj: np.ndarray, options: SampleOptions,
                      rng: np.random.Generator) -> np.ndarray:
    """Points (M, 3) in the object frame where the camera's pixel rays hit the mesh (a depth image)."""
    K = intrinsics(options.image_width, options.image_height, options.fovy_deg)
    rays = scene.create_rays_pinhole(o3d.core.Tensor(K), o3d.core.Tensor(T_cam_obj),
                                     options.image_width, options.image_height)
    hit = scene.cast_rays(rays)
    depth_along_ray = hit["t_hit"].numpy().reshape(-1)
    rays = rays.numpy().reshape(-1, 6)
    seen = np.isfinite(depth_along_ray)
    distance = depth_along_ray[seen].astype(float)
    if options.depth_noise_m > 0:
        distance = distance + rng.normal(0.0, options.depth_noise_m, size=distance.shape)
    directions = rays[seen, 3:].astype(float)
    return rays[seen, :3].astype(float) + distance[:, None] * directions


def random_rotations(count: int, rng: np.random.Generator) -> np.ndarray:
    """(count, 3, 3) rotations drawn uniformly from SO(3)."""
    return Rotation.random(count, random_state=rng).as_matrix()


def nearest_targets(grasps: GraspSet, seen: np.ndarray, visible: np.ndarray, references: np.ndarray,
                    T_cam_obj: np.ndarray, options: SampleOptions) -> np.ndarray:
    """(S,) grasp per reference point (S, 3): the visible grasp whose seen contact lies nearest it.

    The cost is the distance from p to the grasp's nearest seen contact plus
    ``target_approach_weight_m`` · (1 − v · u), u the unit view ray through p, v the grasp's approach
    (both in the object frame): among grasps on one contact, the one approaching along the line of
    sight, which is also the side the camera saw.
    """
    contacts = grasps.contacts[visible]  # (G, 2, 3)
    distance = np.linalg.norm(references[:, None, None] - contacts[None], axis=-1)  # (S, G, 2)
    distance = np.where(seen[visible][None], distance, np.inf).min(axis=2)
    camera = invert_transform(T_cam_obj)[:3, 3]  # camera centre in the object frame
    ray = references - camera
    ray /= np.linalg.norm(ray, axis=1, keepdims=True)
    approach = grasps.transforms[visible, :3, 0]  # (G, 3)
    cost = distance + options.target_approach_weight_m * (1.0 - ray @ approach.T)
    return visible[np.argmin(cost, axis=1)]


def sample_view(scene: o3d.t.geometry.RaycastingScene, vertices: np.ndarray, grasps: GraspSet,
                rotation: np.ndarray, options: SampleOptions, rng: np.random.Generator) -> ViewSamples:
    """The local samples of one view (Eq. 3) of an object with annotated ``grasps``."""
    T_cam_obj = view_pose(vertices, rotation, options.fovy_deg, options.image_width / options.image_height)
    cloud = render_view_cloud(scene, T_cam_obj, options, rng)
    R, n = T_cam_obj[:3, :3], options.num_points
    empty = ViewSamples(np.zeros((0, n, 3), np.float32), np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0),
                        np.zeros(0), np.zeros((0, 3)), np.zeros(0, np.int64), np.zeros(0, np.int64), T_cam_obj,
                        len(cloud), 0)
    if len(cloud) == 0 or len(grasps) == 0:
        return empty
    distance, _ = cKDTree(cloud).query(grasps.contacts.reshape(-1, 3), distance_upper_bound=1.0)
    seen = (distance <= options.visibility_distance_m).reshape(-1, 2)
    visible = np.flatnonzero(seen.sum(axis=1) >= options.min_visible_contacts)
    if len(visible) == 0:
        return empty
    chosen = rng.choice(visible, size=min(options.samples_per_view, len(visible)), replace=False)
    # every reference point is drawn before any crop, so the local and whole-view variants of a
    # dataset share their grasps and reference points (only the crops differ)
    references = []
    for index in chosen:
        contact = rng.choice(np.flatnonzero(seen[index]))
        references.append(grasps.contacts[index, contact] + rng.uniform(-1.0, 1.0, 3) * options.reference_offset_m)
    if options.target == "nearest":
        chosen = nearest_targets(grasps, seen, visible, np.array(references), T_cam_obj, options)
    rows = []
    for index, reference in zip(chosen, references, strict=True):
        if options.crop_mode == "whole":
            inside = np.ones(len(cloud), dtype=bool)
        else:
            inside = np.all(np.abs(cloud - reference) < options.crop_half_size_m, axis=1)
        crop = cloud[inside] - reference
        if len(crop) < options.min_crop_points:
            continue
        picked = crop[resample_indices(len(crop), n, rng)]
        rows.append((index, reference, picked @ R.T, len(crop)))
    if not rows:
        return empty
    index = np.array([row[0] for row in rows], dtype=np.int64)
    reference_obj = np.array([row[1] for row in rows])
    T_cam_grasp_rotation = R @ grasps.transforms[index, :3, :3]
    approach, angle = approach_angle_from_rotation(T_cam_grasp_rotation)
    return ViewSamples(
        points=np.stack([row[2] for row in rows]).astype(np.float32),
        translation=(grasps.centers[index] - reference_obj) @ R.T,
        approach=approach,
        angle=angle,
        width=grasps.widths[index],
        reference=reference_obj @ R.T + T_cam_obj[:3, 3],
        grasp_index=index,
        crop_size=np.array([row[3] for row in rows], dtype=np.int64),
        T_cam_obj=T_cam_obj,
        view_points=len(cloud),
        visible_grasps=len(visible),
    )
