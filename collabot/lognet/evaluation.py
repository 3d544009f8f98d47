"""LoGNet evaluation on the object-level test split, against the baselines the paper argues against.

For each test sample a method predicts a grasp (t̂, v̂, α̂) in the sample's camera frame; it is
scored by translation error ‖t̂ − t‖, approach-angle error ∠(v̂, v), in-plane error |α̂ − α| modulo
the gripper's π symmetry, and — what matters to a robot — physical validity of the predicted pose
on the *true* mesh (``collabot.grasping.validity``). A method that returns no grasp (NaN) counts as
invalid and is left out of the error means, and the count of such samples is reported.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from scipy.spatial import cKDTree

from collabot.data.dataset_object import derived_rng, load_mesh_file
from collabot.data.shards import read_manifest
from collabot.geometry.grasp_frame import approach_angle_from_rotation, rotation_from_approach_angle
from collabot.grasping.analytic_local import analytic_local_grasp, crop_normals
from collabot.grasping.clearance import GripperClearance
from collabot.grasping.options import AnnotationOptions
from collabot.grasping.validity import OUTCOMES, GraspValidator
from collabot.lognet.closing import close_on_cloud
from collabot.lognet.model import LoGNet, angle_from_vector
from collabot.robots.gripper import ROBOTIQ_2F85, GripperModel


@dataclass(frozen=True)
class Predictions:
    """Per-sample predictions in the camera frame (NaN rows: no grasp).

    ``hypotheses``: for LoGNet, every hypothesis per sample, best score first, as (S, M, 3)
    translations, (S, M, 3) approaches and (S, M) angles (M = 1 for the paper's network).
    """

    translation: np.ndarray
    approach: np.ndarray
    angle: np.ndarray
    hypotheses: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None


def evaluation_subset(split: dict[str, np.ndarray], samples: int | None, seed: int) -> dict[str, np.ndarray]:
    """``samples`` crops of ``split`` drawn at random with ``seed``, in their stored order (the whole
    split when ``samples`` is None or not smaller than it)."""
    count = len(split["points"])
    if samples is None or samples >= count:
        return split
    pick = np.sort(np.random.default_rng(seed).choice(count, samples, replace=False))
    return {name: values[pick] for name, values in split.items()}


def predict_lognet(model: LoGNet, points: np.ndarray, batch_size: int = 64) -> Predictions:
    """Batched LoGNet predictions for crops (S, n, 3): the best-scored grasp, and every hypothesis."""
    device = next(model.parameters()).device
    model.eval()
    parts: dict[str, list[np.ndarray]] = {"translation": [], "approach": [], "angle": []}
    with torch.no_grad():
        for start in range(0, len(points), batch_size):
            output = model(torch.as_tensor(points[start:start + batch_size], dtype=torch.float32, device=device))
            translation, approach, angle_vector = output.ranked()
            for name, value in zip(parts, (translation, approach, angle_from_vector(angle_vector)), strict=True):
                parts[name].append(value.double().cpu().numpy())
    translation, approach, angle = (np.concatenate(parts[name]) for name in parts)
    return Predictions(translation[:, 0], approach[:, 0], angle[:, 0], (translation, approach, angle))


def close_predictions(points: np.ndarray, references: np.ndarray, predictions: Predictions,
                      options: AnnotationOptions, seed: int, gripper: GripperModel = ROBOTIQ_2F85) -> Predictions:
    """LoGNet with its inference-time closing step (``collabot.lognet.closing``) on each crop alone.

    The hypotheses are tried best score first; the first that closes on the crop's points (normals
    estimated on the crop, facing its camera at −p) with the closing line in both friction cones and
    the open gripper free of crop points is the grasp, re-centred on its contacts; none: no grasp.
    """
    translation, approach, angle = predictions.hypotheses
    rotations = rotation_from_approach_angle(approach, angle)  # (S, M, 3, 3)
    count = len(points)
    out_t, out_v, out_a = np.full((count, 3), np.nan), np.full((count, 3), np.nan), np.full(count, np.nan)
    for k in range(count):
        crop = np.unique(points[k].astype(float), axis=0)
        if len(crop) < 10:
            continue
        camera = -np.asarray(references[k], dtype=float)[None]  # the crop's camera, in crop coordinates
        normals = crop_normals(crop, camera[0])
        tree = cKDTree(crop)
        clearance = GripperClearance.from_points(crop, options.collision_spacing_m, gripper,
                                                 derived_rng(seed, "closing", k), face_slope=options.friction)
        poses = np.tile(np.eye(4), (rotations.shape[1], 1, 1))
        poses[:, :3, :3], poses[:, :3, 3] = rotations[k], translation[k]
        held = [c for c in close_on_cloud(poses, crop, normals, tree, gripper, options.friction, clearance, camera)
                if c is not None]
        if held:
            out_t[k] = held[0].pose[:3, 3]
            out_v[k], out_a[k] = approach_angle_from_rotation(held[0].pose[:3, :3])
    return Predictions(out_t, out_v, out_a)


def predict_analytic(points: np.ndarray, references: np.ndarray, options: AnnotationOptions, seed: int) -> Predictions:
    """The analytic antipodal sampler on each crop (``analytic_local_grasp``)."""
    count = len(points)
    translation, approach, angle = np.full((count, 3), np.nan), np.full((count, 3), np.nan), np.full(count, np.nan)
    for k in range(count):
        pose = analytic_local_grasp(points[k], references[k], options, derived_rng(seed, "analytic", k))
        if np.isfinite(pose).all():
            translation[k] = pose[:3, 3]
            approach[k], angle[k] = approach_angle_from_rotation(pose[:3, :3])
    return Predictions(translation, approach, angle)


def object_frame_poses(split: dict[str, np.ndarray], predictions: Predictions) -> np.ndarray:
    """Predicted gripper poses (S, 4, 4) in each sample's object (mesh) frame."""
    T_cam_obj = split["T_cam_obj"].astype(float)
    R_cam = rotation_from_approach_angle(np.nan_to_num(predictions.approach, nan=1.0),
                                         np.nan_to_num(predictions.angle))
    center_cam = split["reference"].astype(float) + predictions.translation
    R, p = T_cam_obj[:, :3, :3], T_cam_obj[:, :3, 3]
    poses = np.tile(np.eye(4), (len(R), 1, 1))
    poses[:, :3, :3] = np.einsum("sji,sjk->sik", R, R_cam)  # Rᵀ R_cam
    poses[:, :3, 3] = np.einsum("sji,sj->si", R, center_cam - p)
    missing = ~np.isfinite(predictions.translation).all(axis=1)
    poses[missing] = np.nan
    return poses


def check_validity(dataset_folder: Path, split: dict[str, np.ndarray], poses: np.ndarray,
                   options: AnnotationOptions, seed: int) -> np.ndarray:
    """Validity outcome per sample (``validity.OUTCOMES``), each checked on its object's true mesh."""
    manifest = read_manifest(dataset_folder)
    outcome = np.full(len(poses), "not_finite", dtype=object)
    for obj in np.unique(split["object_index"]):
        rows = np.flatnonzero(split["object_index"] == obj)
        entry = manifest["objects"][int(obj)]
        mesh = load_mesh_file(Path(dataset_folder) / entry["mesh_file"])
        validator = GraspValidator(mesh, options, derived_rng(seed, "validity", entry["id"]))
        outcome[rows] = validator.check(poses[rows]).outcome
    return outcome


def score(split: dict[str, np.ndarray], predictions: Predictions, outcome: np.ndarray) -> dict[str, float]:
    """Error means / medians over samples with a prediction, and validity rates over all samples."""
    have = np.isfinite(predictions.translation).all(axis=1)
    t_err = np.linalg.norm(predictions.translation - split["translation"], axis=1)[have] * 100.0
    cos_v = np.clip(np.einsum("ij,ij->i", predictions.approach[have], split["approach"][have]), -1.0, 1.0)
    v_err = np.degrees(np.arccos(cos_v))
    d_alpha = np.mod(predictions.angle[have] - split["angle"][have], np.pi)
    a_err = np.degrees(np.minimum(d_alpha, np.pi - d_alpha))
    row = {
        "samples": float(len(have)), "no_prediction": float((~have).sum()),
        "translation_err_cm_mean": _mean(t_err), "translation_err_cm_median": _median(t_err),
        "approach_err_deg_mean": _mean(v_err), "approach_err_deg_median": _median(v_err),
        "inplane_err_deg_mean": _mean(a_err), "inplane_err_deg_median": _median(a_err),
        "valid_pct": 100.0 * float(np.mean(outcome == "valid")),
        "valid_of_predicted_pct": 100.0 * float(np.mean(outcome[have] == "valid")) if have.any() else float("nan"),
    }
    for name in OUTCOMES[1:]:
        row[f"{name}_pct"] = 100.0 * float(np.mean(outcome == name))
    return row


def _mean(values: np.ndarray) -> float:
    return float(np.mean(values)) if len(values) else float("nan")


def _median(values: np.ndarray) -> float:
    return float(np.median(values)) if len(values) else float("nan")
