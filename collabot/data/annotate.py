"""Antipodal two-finger grasp annotation on a mesh (the DA²-style labels LoGNet learns from).

A first contact is drawn on the surface (area-weighted); a ray from it, inside the friction cone
around the inward normal, finds the opposite surface where it leaves the object. The pair is an
antipodal grasp when the width fits the Robotiq 2F-85 stroke and the exit normal also lies
within the cone. Each pair is then tried with several approach directions about its closing
axis; an approach is free only if no surface point lies inside the open gripper's boxes or in
the space the fingers sweep while closing, and the grasp takes the middle of the widest run of
free approaches (the most clearance; one label per geometry rather than a random pick). Dual
grasps (pairs of grasps far apart) are scored with ω, MSV and f_max from first principles.
"""

from __future__ import annotations

import numpy as np
import open3d as o3d
import trimesh

from collabot.data.grasp_set import GraspSet
from collabot.errors import StageFailure
from collabot.grasping.clearance import GripperClearance, grasp_frames, plane_basis, raycasting_scene, sample_surface
from collabot.grasping.grasp import GraspPose
from collabot.grasping.metrics import evaluate_grasps
from collabot.grasping.options import AnnotationOptions
from collabot.robots.gripper import ROBOTIQ_2F85, GripperModel

_RAY_EPSILON = 1e-5
_CHUNK = 256  # contact pairs per clearance check








def _directions_in_cone(axes: np.ndarray, half_angle: float, rng: np.random.Generator) -> np.ndarray:
    """Unit directions drawn uniformly on the spherical cap of ``half_angle`` around each axis (m, 3)."""
    m = len(axes)
    cos_theta = 1.0 - rng.random(m) * (1.0 - np.cos(half_angle))
    sin_theta = np.sqrt(np.clip(1.0 - cos_theta**2, 0.0, None))
    phi = rng.random(m) * 2.0 * np.pi
    t1, t2 = plane_basis(axes)
    return cos_theta[:, None] * axes + sin_theta[:, None] * (np.cos(phi)[:, None] * t1 + np.sin(phi)[:, None] * t2)


def antipodal_pairs(mesh: trimesh.Trimesh, scene: o3d.t.geometry.RaycastingScene, options: AnnotationOptions,
                    gripper: GripperModel, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Contact pairs (m, 2, 3) and inward normals (m, 2, 3) that pass the width and friction-cone tests."""
    points, outward = sample_surface(mesh, options.surface_samples, rng)
    inward = -outward
    half_angle = np.arctan(options.friction)
    directions = _directions_in_cone(inward, options.cone_fraction * half_angle, rng)
    rays = np.hstack([points + _RAY_EPSILON * directions, directions]).astype(np.float32)
    hit = scene.cast_rays(o3d.core.Tensor(rays))
    distance = hit["t_hit"].numpy().astype(float) + _RAY_EPSILON
    exit_outward = hit["primitive_normals"].numpy().astype(float)
    finite = np.isfinite(distance)
    width_ok = finite & (distance >= options.min_width_m) & (distance <= gripper.stroke - options.width_margin_m)
    cos_limit = np.cos(half_angle)
    # The ray must leave the solid (exit face points along it) within the cone at the far contact.
    cone_ok = np.einsum("ij,ij->i", directions, exit_outward) >= cos_limit
    keep = width_ok & cone_ok
    far = points[keep] + distance[keep, None] * directions[keep]
    contacts = np.stack([points[keep], far], axis=1)
    normals = np.stack([inward[keep], -exit_outward[keep]], axis=1)
    return contacts, normals


















def score_pairs(grasps: GraspSet, pairs: np.ndarray, center_of_mass: np.ndarray, mass: float,
                friction: float) -> dict[str, np.ndarray]:
    """ω, MSV and f_max (per unit weight; NaN when infeasible) of each dual grasp under gravity −z."""
    scores = {"force_closure": [], "dexterity": [], "torque_optimization": []}
    for pair in pairs:
        poses = [GraspPose(grasps.transforms[i], float(grasps.widths[i]), grasps.contacts[i], grasps.normals[i])
                 for i in pair]
        metrics = evaluate_grasps(poses, center_of_mass, mass, friction)
        scores["force_closure"].append(metrics.omega)
        scores["dexterity"].append(metrics.msv)
        scores["torque_optimization"].append(metrics.f_max)
    return {key: np.asarray(values, dtype=float) for key, values in scores.items()}


def _dual_pairs(centers: np.ndarray, count: int, min_distance: float, rng: np.random.Generator) -> np.ndarray:
    """Up to ``count`` distinct index pairs whose grasp centres lie at least ``min_distance`` apart."""
    n = len(centers)
    if n < 2 or count == 0:
        return np.zeros((0, 2), dtype=np.int64)
    i, j = np.triu_indices(n, k=1)
    far = np.linalg.norm(centers[i] - centers[j], axis=1) >= min_distance
    options = np.flatnonzero(far)
    chosen = rng.choice(options, size=min(count, len(options)), replace=False) if len(options) else options
    return np.stack([i[np.sort(chosen)], j[np.sort(chosen)]], axis=1).astype(np.int64)


def annotate_grasps(mesh: trimesh.Trimesh, options: AnnotationOptions, rng: np.random.Generator,
                    center_of_mass: np.ndarray | None = None, mass_kg: float | None = None,
                    gripper: GripperModel = ROBOTIQ_2F85) -> GraspSet:
    """Collision-free antipodal grasps on ``mesh`` and scored dual-grasp pairs.

    Raises:
        StageFailure("local_grasp"): the mesh yields no collision-free antipodal grasp.
    """
    scene = raycasting_scene(mesh)
    contacts, normals = antipodal_pairs(mesh, scene, options, gripper, rng)
    if len(contacts) == 0:
        raise StageFailure("local_grasp", "no antipodal contact pair fits the gripper stroke and friction cone")
    clearance = GripperClearance(mesh, options.collision_spacing_m, gripper, rng, face_slope=options.friction)
    # Pairs are checked in a random order, a chunk at a time, until ``max_grasps`` pass: the clearance
    # check is the annotation's main cost, and the pairs left unchecked are a random remainder.
    order = rng.permutation(len(contacts))
    y = np.zeros((len(contacts), 3))
    free = np.zeros((len(contacts), options.approach_angles), dtype=bool)
    found = 0
    for start in range(0, len(order), _CHUNK):
        chunk = order[start:start + _CHUNK]
        y[chunk], free[chunk] = clearance.free_angles(contacts[chunk], options.approach_angles)
        found += int(free[chunk].any(axis=1).sum())
        if found >= options.max_grasps:
            break
    usable = np.array([i for i in order[:start + _CHUNK] if free[i].any()], dtype=np.int64)[: options.max_grasps]
    if len(usable) == 0:
        raise StageFailure("local_grasp", "every antipodal pair collides with the gripper at every approach")
    usable = np.sort(usable)
    chosen = contacts[usable]
    grasps = GraspSet(
        transforms=grasp_frames(chosen, y[usable], free[usable]),
        contacts=chosen,
        normals=normals[usable],
        widths=np.linalg.norm(chosen[:, 0] - chosen[:, 1], axis=1),
    )
    com = np.asarray(mesh.center_mass if mesh.is_volume else mesh.centroid, dtype=float) \
        if center_of_mass is None else np.asarray(center_of_mass, dtype=float)
    pairs = _dual_pairs(grasps.centers, options.pairs, options.min_pair_distance_m, rng)
    quality = score_pairs(grasps, pairs, com, mass_kg or options.default_mass_kg, options.friction)
    return GraspSet(grasps.transforms, grasps.contacts, grasps.normals, grasps.widths, pairs, quality)
