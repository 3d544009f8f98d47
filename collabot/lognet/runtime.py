"""LoGNet's loss (paper Eq. 4), checkpoints, and world-frame inference around reference points.

The model itself lives in ``collabot.lognet.model`` and its config in
``collabot.lognet.config``; their public names are re-exported here so callers import
everything LoGNet from one module.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F  # noqa: N812 (the torch convention)
from pydantic import ValidationError
from scipy.spatial import cKDTree

from collabot.artifacts import atomic_path
from collabot.checkpoints import read_payload
from collabot.data.resampling import resample_indices
from collabot.errors import ArtifactError
from collabot.geometry.grasp_frame import rotation_from_approach_angle
from collabot.lognet.config import LoGNetConfig
from collabot.lognet.model import LoGNet, LoGNetOutput, angle_from_vector, angle_to_vector

__all__ = [
    "CHECKPOINT_FORMAT",
    "LoGNet",
    "LoGNetConfig",
    "LoGNetOutput",
    "angle_from_vector",
    "angle_to_vector",
    "load_checkpoint",
    "lognet_loss",
    "predict_world_grasps",
    "save_checkpoint",
]

CHECKPOINT_FORMAT = "collabot.lognet/1"
NORM_EPS = 1e-12  # inside the square root of ‖·‖₂: its gradient is undefined at 0 otherwise


def _distance(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """(B,) ‖a − b‖₂ with a finite gradient at a = b; exactly 0 there (√ε is subtracted)."""
    squared = torch.sum((a - b) ** 2, dim=-1)
    return torch.sqrt(squared + NORM_EPS) - NORM_EPS**0.5


def _pose_terms(translation: torch.Tensor, approach: torch.Tensor, angle_vector: torch.Tensor, t: torch.Tensor,
                v: torch.Tensor, alpha: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Eq. (4)'s three terms of predictions (..., ·) against targets broadcast to them."""
    approach_term = _distance(approach, v)
    translation_term = _distance(translation, t)
    cosine = torch.sum(angle_vector * angle_to_vector(alpha), dim=-1)  # cos 2(α̂ − α)
    return approach_term, translation_term, (1.0 - cosine) / 2.0


def lognet_loss(output: LoGNetOutput, target_translation: torch.Tensor, target_approach: torch.Tensor,
                target_angle: torch.Tensor, weights: tuple[float, float, float] = (1.0, 1.0, 1.0),
                relax: float = 0.05, score_weight: float = 0.1,
                ) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
    """Eq. (4): λ1‖v̂ − v‖₂ + λ2‖t̂ − t‖₂ + λ3 sin²(α̂ − α), averaged over the batch.

    The paper sums over the data set; the mean differs by the constant factor 1/B, which only
    rescales the learning rate (Adam is invariant to it) and keeps the loss comparable across batch
    sizes. sin²(α̂ − α) is computed from the predicted unit vector (c, s) = (cos 2α̂, sin 2α̂) as
    (1 − (c cos 2α + s sin 2α)) / 2, which is zero for a perfect prediction and identical for α and
    α + π (the gripper's symmetry).

    With M > 1 hypotheses (``output.hypotheses``) the loss is winner-takes-all: Eq. (4) of the
    hypothesis nearest the target, weighted 1 − ``relax``, plus the mean over all M weighted
    ``relax`` (so that no hypothesis stops learning), plus ``score_weight`` times the cross-entropy
    of the scores against the winner. One crop may show several grasps (an edge holds many): the
    hypotheses spread over them rather than regressing to their mean, and the scores learn which
    one the crop's target usually is.

    Args:
        output: predictions for B crops (``approach`` and ``angle_vector`` unit, as ``LoGNet`` returns).
        target_translation: (B, 3) grasp centre minus reference point [m].
        target_approach: (B, 3) unit approach vectors.
        target_angle: (B,) in-plane angles [rad].
        weights: (λ1, λ2, λ3) for the approach, translation and angle terms (the paper uses 1, 1, 1).
        relax: the winner-takes-all loss's weight on every hypothesis (M > 1 only).
        score_weight: the weight of the scores' cross-entropy (M > 1 only).

    Returns:
        The scalar loss (with gradient) and the unweighted batch-mean terms ``approach``,
        ``translation`` and ``angle`` of the prediction (M > 1: the winner; detached, for logging).
    """
    dtype = output.translation.dtype
    t = target_translation.to(output.translation.device, dtype)
    v = target_approach.to(output.approach.device, dtype)
    alpha = target_angle.to(output.angle_vector.device, dtype).reshape(-1)
    l1, l2, l3 = weights
    many = output.hypotheses
    if many is None:
        approach, translation, angle = _pose_terms(output.translation, output.approach, output.angle_vector,
                                                   t, v, alpha)
        total = (l1 * approach + l2 * translation + l3 * angle).mean()
    else:
        terms = _pose_terms(many.translation, many.approach, many.angle_vector, t[:, None], v[:, None], alpha[:, None])
        each = l1 * terms[0] + l2 * terms[1] + l3 * terms[2]  # (B, M)
        winner = each.detach().argmin(dim=1)
        rows = torch.arange(len(winner), device=winner.device)
        approach, translation, angle = (term[rows, winner] for term in terms)
        total = ((1.0 - relax) * each[rows, winner] + relax * each.mean(dim=1)).mean() \
            + score_weight * F.cross_entropy(many.logits, winner)
    parts = {"approach": approach.mean().detach(), "translation": translation.mean().detach(),
             "angle": angle.mean().detach()}
    return total, parts


# --------------------------------------------------------------------------------------------- checkpoints

def _check_plain(value: object, where: str) -> None:
    """Raise TypeError unless ``value`` is what ``torch.load(weights_only=True)`` can read back."""
    if value is None or isinstance(value, (bool, int, float, str, torch.Tensor)):
        return
    if isinstance(value, Mapping):
        for key, item in value.items():
            if not isinstance(key, (str, int)):
                raise TypeError(f"{where}: key {key!r} is a {type(key).__name__}, not a str or int")
            _check_plain(item, f"{where}[{key!r}]")
        return
    if isinstance(value, (list, tuple)):
        for index, item in enumerate(value):
            _check_plain(item, f"{where}[{index}]")
        return
    raise TypeError(f"{where}: a {type(value).__module__}.{type(value).__name__} is not a tensor or primitive")


def save_checkpoint(path: Path | str, model: LoGNet, config: LoGNetConfig, extra: dict | None = None) -> Path:
    """Write the model's weights, its config and ``extra`` (epoch, optimizer state, ...) atomically.

    The file is written to a temporary file in the same folder and moved into place with
    ``os.replace``, so a crash mid-write never leaves a truncated checkpoint under ``path``.
    Everything stored is plain tensors and primitives, so ``torch.load(weights_only=True)`` (which
    executes no pickled code) reads it back.

    Args:
        path: destination file (its folder is created).
        model: the network.
        config: its configuration (normally ``model.config``).
        extra: more plain values to keep; an optimizer's ``state_dict()`` qualifies.

    Returns:
        ``path`` as a ``Path``.
    """
    path = Path(path)
    extra = dict(extra or {})
    _check_plain(extra, "extra")
    payload = {
        "format": CHECKPOINT_FORMAT,
        "config": config.to_dict(),
        "state_dict": {name: tensor.detach().cpu() for name, tensor in model.state_dict().items()},
        "extra": extra,
    }
    with atomic_path(path) as temporary:
        torch.save(payload, temporary)
    return path


def load_checkpoint(path: Path | str, device: str | torch.device = "cpu") -> tuple[LoGNet, dict]:
    """Rebuild a LoGNet from ``save_checkpoint``'s file, in eval mode on ``device``.

    Raises:
        ArtifactError: the file is missing, unreadable, not a LoGNet checkpoint, or its weights do
            not fit its config; the message names the file.
    """
    path = Path(path)
    payload = read_payload(path, CHECKPOINT_FORMAT, "LoGNet", device)
    try:
        config = LoGNetConfig.model_validate(payload["config"])
        model = LoGNet(config)
        model.load_state_dict(payload["state_dict"])
    except (KeyError, TypeError, ValidationError, RuntimeError) as error:
        raise ArtifactError(f"{path}: checkpoint does not fit a LoGNet ({type(error).__name__}: {error})") from error
    return model.to(device).eval(), dict(payload.get("extra", {}))


# --------------------------------------------------------------------------------------------- inference

def _rotation_world_cam(T_world_cam: np.ndarray | None) -> np.ndarray:
    if T_world_cam is None:
        return np.eye(3)
    T = np.asarray(T_world_cam, dtype=float)
    if T.shape not in ((3, 3), (4, 4)):
        raise ValueError(f"T_world_cam must be a (3, 3) rotation or (4, 4) pose, got shape {T.shape}")
    R = T[:3, :3]
    if not (np.allclose(R.T @ R, np.eye(3), atol=1e-6) and np.linalg.det(R) > 0):
        raise ValueError("T_world_cam's rotation is not a proper rotation matrix")
    return R


def predict_world_grasps(model: LoGNet, cloud_world: np.ndarray, reference_points_world: np.ndarray,
                         crop_half_size: float, num_points: int, rng: np.random.Generator, *,
                         T_world_cam: np.ndarray | None = None, min_crop_points: int = 64,
                         bf16: bool = False, every_hypothesis: bool = False) -> np.ndarray:
    """World-frame gripper poses around each reference point, from one batched forward pass.

    Each crop is {x ∈ cloud : ‖x − p‖∞ < crop_half_size} (the cube axis-aligned in the world frame,
    as the training crops are axis-aligned in the object frame), centred on p, rotated into the
    camera frame and resampled to ``num_points`` like the training samples. The network predicts
    (t̂, v̂, α̂) in the camera frame; the pose is centre p + R_world_cam t̂ and rotation
    R_world_cam · R(v̂, α̂) (``collabot.geometry.grasp_frame``: x approach, y closing, z = x × y,
    origin between the fingers). α̂ is turned into a rotation in the camera frame because its
    reference axes depend on the frame v̂ is expressed in.

    Args:
        model: a LoGNet; run in eval mode (its mode is restored afterwards) on its own device.
        cloud_world: (M, 3) points in the world frame [m].
        reference_points_world: (K, 3) reference points p in the world frame [m].
        crop_half_size: r, half the crop cube's edge [m] (the dataset's ``crop_half_size_m``).
        num_points: points per crop fed to the network (normally ``model.config.num_points``).
        rng: random source of the resampling.
        T_world_cam: camera pose in the world frame, (3, 3) or (4, 4); only its rotation is used
            (crops are centred, so the camera position does not matter). Default: identity, i.e.
            the network sees world-frame crops.
        min_crop_points: crops with fewer points yield a NaN pose (too little surface to grasp).
        bf16: run under ``torch.autocast(dtype=torch.bfloat16)``.
        every_hypothesis: return all M hypotheses of a multi-hypothesis network, best score first.

    Returns:
        (K, 4, 4) float64 poses T_world_gripper (the best-scored hypothesis), or (K, M, 4, 4) with
        ``every_hypothesis``; every entry NaN where the crop had too few points.
    """
    cloud = np.asarray(cloud_world, dtype=float).reshape(-1, 3)
    references = np.asarray(reference_points_world, dtype=float)
    if references.ndim != 2 or references.shape[1] != 3:
        raise ValueError(f"reference_points_world must be (K, 3), got shape {references.shape}")
    if not crop_half_size > 0 or num_points < 1 or min_crop_points < 1:
        raise ValueError("crop_half_size, num_points and min_crop_points must be positive")
    R_world_cam = _rotation_world_cam(T_world_cam)
    count = model.config.hypotheses if every_hypothesis else 1
    poses = np.full((len(references), count, 4, 4), np.nan)
    crops, valid = [], []
    if len(cloud) and len(references):
        # A k-d tree's Chebyshev ball (the closed cube) is 1.5–2.5× faster than a linear scan per
        # reference point at M = 50k–300k, K = 15–64; the strict "< r" of Eq. (3) is applied after.
        neighbours = cKDTree(cloud).query_ball_point(references, crop_half_size, p=np.inf)
        for k, (reference, indices) in enumerate(zip(references, neighbours, strict=True)):
            local = cloud[np.sort(np.asarray(indices, dtype=np.int64))] - reference  # sorted: order-independent
            local = local[np.all(np.abs(local) < crop_half_size, axis=1)]
            if len(local) < min_crop_points:
                continue
            # the resampled crop's distinct points: its repeats would not change the max-pooled feature
            crops.append(local[np.unique(resample_indices(len(local), num_points, rng))])
            valid.append(k)
    if not valid:
        return poses if every_hypothesis else poses[:, 0]
    device = next(model.parameters()).device
    batch = [torch.from_numpy((crop @ R_world_cam).astype(np.float32)).to(device)  # rows: R_cam_world (x − p)
             for crop in crops]
    was_training = model.training
    model.eval()
    try:
        with torch.no_grad(), torch.autocast(device.type, dtype=torch.bfloat16, enabled=bf16):
            output = model.forward_sets(batch)
    finally:
        model.train(was_training)
    translation, approach, angle_vector = output.ranked()
    if not every_hypothesis:
        translation, approach, angle_vector = translation[:, :1], approach[:, :1], angle_vector[:, :1]
    R_cam_grasp = rotation_from_approach_angle(approach.double().cpu().numpy(),
                                               angle_from_vector(angle_vector).double().cpu().numpy())
    poses[valid, :, :3, :3] = R_world_cam @ R_cam_grasp
    poses[valid, :, :3, 3] = references[valid][:, None] + translation.double().cpu().numpy() @ R_world_cam.T
    poses[valid, :, 3] = (0.0, 0.0, 0.0, 1.0)
    return poses if every_hypothesis else poses[:, 0]
