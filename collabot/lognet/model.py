"""LoGNet (paper, "Network Architecture"): a PointNet backbone and three MLP heads for t, v and α.

The backbone is PointNet without T-Nets: a shared per-point MLP 3 → 64 → 64 → 64 → 128 → 1024 and a
max-pool over the points, giving a 1024-d feature of the crop. Three heads 1024 → 256 → 128 → out
predict the grasp centre relative to the reference point t (3), the approach v (3, unit) and the
in-plane angle α as the unit 2-vector (cos 2α, sin 2α).

Why (cos 2α, sin 2α): a two-finger gripper is the same grasp at α and α + π, so α lives on a circle
of circumference π. Doubling the angle maps that circle once onto the unit circle: the vector is
continuous in the grasp (no jump at α = 0 ≡ π, unlike regressing α itself) and identical for α and
α + π, so the network is never asked to tell the two apart. α̂ = atan2(s, c) / 2 mod π.

Why several hypotheses (``hypotheses`` M > 1, not the paper's): one crop of an edge shows many
grasps a few centimetres apart, with different closing axes and approaches; a network asked for one
grasp per crop regresses to their mean, which is often no grasp at all. With M heads' worth of
outputs and a score per hypothesis, trained winner-takes-all (``runtime.lognet_loss``), the
hypotheses spread over the grasps a crop admits and the scores learn which the crop's target
usually is; the prediction is the best-scored hypothesis, and the closing step may try the others.

Why BatchNorm in the backbone and LayerNorm in the heads (the defaults): the per-point layers see
B·N rows per step (2048 points per crop), so their batch statistics are well estimated even at
tiny batches (on toy plane crops, batch 1 showed no train/eval gap, and BatchNorm beat LayerNorm
on held-out crops at batch 2 and 8), and in eval mode a BatchNorm folds into the preceding
``Linear`` for free. The heads see only B rows, where BatchNorm statistics are noisy at small
batches (undefined at B = 1), so they use LayerNorm, which does not depend on the batch.

Speed: the (B·N, 1024) output of the last shared layer is 8 MB per crop in fp32, so the textbook
path is bound by memory traffic (about 90 crops/s on 2 cores). In eval mode the fused path runs the
shared MLP on chunks of about 1024 points that stay in the L2 cache, folds BatchNorm into the
weights, and takes the max *before* the last bias and ReLU (exact: max_n relu(z_n + b) =
relu(max_n z_n + b) per channel): about 370 crops/s. In training, the last layer's BatchNorm
statistics follow from the mean and covariance of its 128-d input, so that layer too is folded and
evaluated only at each channel's argmax point, with the same values and gradients as the textbook
path (about 3.5× the training throughput). bf16 autocast works but is about 2× *slower* than fp32
on a CPU without AMX. ``benchmarks/lognet_inference.py`` measures all of these.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import torch
import torch.nn.functional as F  # noqa: N812 (the torch convention)
from torch import nn

from collabot.errors import ConfigError
from collabot.lognet.config import LoGNetConfig, Norm


@dataclass(frozen=True)
class Hypotheses:
    """All M grasps a multi-hypothesis LoGNet predicts per crop, and their scores.

    Attributes:
        translation: (B, M, 3) grasp centres minus reference point [m].
        approach: (B, M, 3) unit approach vectors.
        angle_vector: (B, M, 2) unit vectors (cos 2α, sin 2α).
        logits: (B, M) scores; their softmax is the network's belief that a hypothesis is the one
            nearest the target (what the winner-takes-all loss trains it to say).
    """

    translation: torch.Tensor
    approach: torch.Tensor
    angle_vector: torch.Tensor
    logits: torch.Tensor


@dataclass(frozen=True)
class LoGNetOutput:
    """Predictions for a batch of B crops, all in the crops' frame (the camera frame in training).

    Attributes:
        translation: (B, 3) grasp centre minus reference point [m].
        approach: (B, 3) unit approach vectors.
        angle_vector: (B, 2) unit vectors (cos 2α, sin 2α).
        hypotheses: every hypothesis of a network with M > 1 (the fields above hold the
            best-scored one); None for the paper's single-grasp network.
    """

    translation: torch.Tensor
    approach: torch.Tensor
    angle_vector: torch.Tensor
    hypotheses: Hypotheses | None = None

    @property
    def angle(self) -> torch.Tensor:
        """(B,) in-plane angles α̂ = atan2(s, c) / 2 in [0, π) [rad]."""
        return angle_from_vector(self.angle_vector)

    def ranked(self) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(B, M, 3) translations, (B, M, 3) approaches and (B, M, 2) angle vectors, best score
        first (M = 1 for the paper's network): what the closing step tries, in order."""
        many = self.hypotheses
        if many is None:
            return self.translation[:, None], self.approach[:, None], self.angle_vector[:, None]
        order = torch.argsort(many.logits, dim=1, descending=True)[..., None]
        return tuple(torch.take_along_dim(value, order, dim=1)
                     for value in (many.translation, many.approach, many.angle_vector))


def angle_from_vector(angle_vector: torch.Tensor) -> torch.Tensor:
    """(...,) angles in [0, π) [rad] from (..., 2) vectors (cos 2α, sin 2α)."""
    angle = torch.remainder(torch.atan2(angle_vector[..., 1], angle_vector[..., 0]) / 2, math.pi)
    # float32(π) > π: a tiny negative half-angle wraps to exactly float32(π); that grasp is α = 0.
    return torch.where(angle >= math.pi, angle - math.pi, angle)


def angle_to_vector(angle: torch.Tensor) -> torch.Tensor:
    """(..., 2) unit vectors (cos 2α, sin 2α) from angles (...,) [rad]; equal for α and α + π."""
    return torch.stack([torch.cos(2 * angle), torch.sin(2 * angle)], dim=-1)


def _norm_layer(kind: Norm, width: int) -> nn.Module:
    if kind == "batch":
        return nn.BatchNorm1d(width)
    if kind == "layer":
        return nn.LayerNorm(width)
    return nn.Identity()


def _head(in_dim: int, hidden: tuple[int, ...], out_dim: int, norm: Norm) -> nn.Sequential:
    layers: list[nn.Module] = []
    for width in hidden:
        layers += [nn.Linear(in_dim, width, bias=norm != "batch"), _norm_layer(norm, width), nn.ReLU()]
        in_dim = width
    layers.append(nn.Linear(in_dim, out_dim))
    return nn.Sequential(*layers)


class LoGNet(nn.Module):
    """PointNet backbone (no T-Nets) + heads for translation, approach and (cos 2α, sin 2α).

    Args:
        config: widths and conventions.
        chunk_points: rows per chunk of the fused eval path and of the training path's argmax search
            (does not change the result beyond float rounding; about 1024 keeps a chunk's
            (rows, 1024) fp32 features within the L2 cache; 512–4096 measured within about 15 %).
    """

    def __init__(self, config: LoGNetConfig | None = None, chunk_points: int = 1024) -> None:
        super().__init__()
        self.config = config or LoGNetConfig()
        if chunk_points < 1:
            raise ConfigError(f"must be positive, got {chunk_points}", field="chunk_points")
        self.chunk_points = chunk_points
        dims = (3, *self.config.point_dims)
        use_bias = self.config.point_norm != "batch"  # a BatchNorm's shift makes the bias redundant
        self.point_linears = nn.ModuleList(nn.Linear(i, o, bias=use_bias) for i, o in itertools.pairwise(dims))
        self.point_norms = nn.ModuleList(_norm_layer(self.config.point_norm, o) for o in dims[1:])
        feature, hidden, norm = self.config.feature_dim, self.config.head_dims, self.config.head_norm
        m = self.config.hypotheses
        self.translation_head = _head(feature, hidden, 3 * m, norm)
        self.approach_head = _head(feature, hidden, 3 * m, norm)
        self.angle_head = _head(feature, hidden, 2 * m, norm)
        self.score_head = _head(feature, hidden, m, norm) if m > 1 else None

    def forward(self, points: torch.Tensor) -> LoGNetOutput:
        """Predict one grasp per crop (and, with M > 1 hypotheses, all M with their scores).

        Args:
            points: (B, N, 3) crops centred on their reference points [m], any N ≥ 1.

        Returns:
            ``LoGNetOutput`` with float32 tensors (also under bf16 autocast).
        """
        if points.ndim != 3 or points.shape[-1] != 3 or points.shape[1] == 0:
            raise ValueError(f"points must be (B, N, 3) with N ≥ 1, got {tuple(points.shape)}")
        x = points / self.config.point_scale_m
        if not self.training:
            feature = self._feature_fused(x)
        elif self.config.point_norm == "layer":  # a LayerNorm after the last layer does not commute with the max
            feature = self._feature_reference(x)
        else:
            feature = self._feature_train(x)
        return self._heads(feature)

    def forward_sets(self, crops: Sequence[torch.Tensor]) -> LoGNetOutput:
        """``forward`` of crops of any sizes (n_k, 3), eval mode only, as one batch of outputs.

        Every layer before the max acts on each point alone, and in eval mode BatchNorm uses its
        running statistics, so a crop padded with repeats of its own points (as resampling pads a
        sparse crop to N) has the same feature as its distinct points: a sparse crop then costs
        its real points, not N (at 320 × 240 most crops hold a few hundred).
        """
        if self.training:
            raise RuntimeError("forward_sets is the eval path; call model.eval() first")
        if not crops or any(c.ndim != 2 or c.shape[-1] != 3 or c.shape[0] == 0 for c in crops):
            raise ValueError("crops must be a non-empty sequence of (n, 3) tensors with n ≥ 1")
        feature = torch.cat([self._feature_fused(crop[None] / self.config.point_scale_m) for crop in crops])
        return self._heads(feature)

    def _heads(self, feature: torch.Tensor) -> LoGNetOutput:
        """The heads' outputs of (B, F) global features."""
        batch, m = len(feature), self.config.hypotheses
        translation = self.translation_head(feature).float().view(batch, m, 3) * self.config.point_scale_m
        approach = F.normalize(self.approach_head(feature).float().view(batch, m, 3), dim=-1, eps=1e-8)
        angle_vector = F.normalize(self.angle_head(feature).float().view(batch, m, 2), dim=-1, eps=1e-8)
        if self.score_head is None:
            return LoGNetOutput(translation[:, 0], approach[:, 0], angle_vector[:, 0])
        logits = self.score_head(feature).float()
        best = logits.argmax(dim=1)
        rows = torch.arange(batch, device=best.device)
        return LoGNetOutput(translation[rows, best], approach[rows, best], angle_vector[rows, best],
                            Hypotheses(translation, approach, angle_vector, logits))

    def _feature_reference(self, x: torch.Tensor) -> torch.Tensor:
        """(B, F) global features the textbook way (all layers on all B·N rows, then the max)."""
        batch, count, _ = x.shape
        h = x.reshape(batch * count, 3)
        for linear, norm in zip(self.point_linears, self.point_norms, strict=True):
            h = F.relu(norm(linear(h)))
        return h.view(batch, count, -1).amax(dim=1)

    def _chunks(self, count: int) -> tuple[int, list[int]]:
        """(crops per chunk, point bounds of a crop's pieces) for chunks of about ``chunk_points`` rows."""
        pieces = max(1, math.ceil(count / self.chunk_points))
        return max(1, self.chunk_points // count), [round(i * count / pieces) for i in range(pieces + 1)]

    def _folded_layers(self) -> list[tuple[torch.Tensor, torch.Tensor | None, nn.Module | None]]:
        """Per shared layer (W, b, LayerNorm or None) with an eval-mode BatchNorm folded into W and b."""
        layers = []
        for linear, norm in zip(self.point_linears, self.point_norms, strict=True):
            weight, bias = linear.weight, linear.bias
            if isinstance(norm, nn.BatchNorm1d):
                scale = norm.weight * torch.rsqrt(norm.running_var + norm.eps)
                shift = norm.running_mean if bias is None else norm.running_mean - bias
                weight, bias = weight * scale[:, None], norm.bias - shift * scale
            layers.append((weight, bias, norm if isinstance(norm, nn.LayerNorm) else None))
        return layers

    def _feature_fused(self, x: torch.Tensor) -> torch.Tensor:
        """(B, F) global features chunk by chunk (eval mode only: BatchNorm uses running statistics)."""
        batch, count, _ = x.shape
        *hidden, (last_weight, last_bias, last_norm) = self._folded_layers()
        crops_per_chunk, bounds = self._chunks(count)
        late_bias = last_norm is None  # then the last bias and ReLU commute with the max
        features = []
        for b0 in range(0, batch, crops_per_chunk):
            b1 = min(batch, b0 + crops_per_chunk)
            best = None
            for i0, i1 in itertools.pairwise(bounds):
                h = x[b0:b1, i0:i1].reshape(-1, 3)
                for weight, bias, norm in hidden:
                    h = F.linear(h, weight, bias)
                    h = F.relu(norm(h) if norm is not None else h)
                h = h.view(b1 - b0, i1 - i0, -1)
                if late_bias:  # (g, F, n): the max runs over the contiguous axis
                    piece = torch.matmul(last_weight, h.transpose(1, 2)).amax(dim=2)
                else:
                    piece = F.relu(last_norm(F.linear(h, last_weight, last_bias))).amax(dim=1)
                best = piece if best is None else torch.maximum(best, piece)
            features.append(best)
        feature = torch.cat(features)
        if late_bias:
            feature = F.relu(feature + last_bias) if last_bias is not None else F.relu(feature)
        return feature

    def _feature_train(self, x: torch.Tensor) -> torch.Tensor:
        """(B, F) training-mode features equal to ``_feature_reference``, without the (B·N, F) tensors.

        The last layer's BatchNorm is a per-channel affine map y = s·z + c whose batch statistics
        follow from the mean and covariance of its (B·N, C) input h: mean z = W·mean h, var z_j =
        w_jᵀ Σ_h w_j. With it folded into (W', b'), max_n relu(y_n) = relu(h_{n*}·w'_j + b'_j) where
        n* is each channel's argmax, found without gradient chunk by chunk; only the B × F chosen
        rows enter the graph. Values and gradients match the textbook path (the max's gradient goes
        to the argmax row either way); the running statistics are updated as BatchNorm1d does.
        """
        batch, count, _ = x.shape
        h = x.reshape(batch * count, 3)
        for linear, norm in zip(self.point_linears[:-1], self.point_norms[:-1], strict=True):
            h = F.relu(norm(linear(h)))
        weight, bias = self._last_affine_train(h)
        h = h.view(batch, count, -1)
        with torch.no_grad():
            index = self._argmax_points(h.detach(), weight.detach())
        rows = torch.gather(h, 1, index.unsqueeze(-1).expand(-1, -1, h.shape[-1]))  # (B, F, C)
        z = torch.einsum("bfc,fc->bf", rows, weight)
        return F.relu(z + bias) if bias is not None else F.relu(z)

    def _last_affine_train(self, h: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor | None]:
        """(W', b') of the last layer with its BatchNorm folded in from the batch statistics of h (R, C)."""
        linear, norm = self.point_linears[-1], self.point_norms[-1]
        if not isinstance(norm, nn.BatchNorm1d):
            return linear.weight, linear.bias
        rows = h.shape[0]
        mean_h = h.mean(dim=0)
        centred = h - mean_h
        covariance = centred.t() @ centred / rows
        mean = linear.weight @ mean_h + (linear.bias if linear.bias is not None else 0.0)
        variance = ((linear.weight @ covariance) * linear.weight).sum(dim=1).clamp_min(0.0)
        if norm.track_running_stats and norm.running_mean is not None:
            with torch.no_grad():
                norm.num_batches_tracked += 1
                momentum = norm.momentum if norm.momentum is not None else 1.0 / float(norm.num_batches_tracked)
                norm.running_mean.lerp_(mean.detach(), momentum)
                norm.running_var.lerp_(variance.detach() * rows / max(rows - 1, 1), momentum)
        scale = norm.weight * torch.rsqrt(variance + norm.eps)
        return linear.weight * scale[:, None], norm.bias - mean * scale

    def _argmax_points(self, h: torch.Tensor, weight: torch.Tensor) -> torch.Tensor:
        """(B, F) index of the point maximising each channel of h (B, N, C) @ weightᵀ, chunk by chunk."""
        batch, count, _ = h.shape
        crops_per_chunk, bounds = self._chunks(count)
        indices = []
        for b0 in range(0, batch, crops_per_chunk):
            b1 = min(batch, b0 + crops_per_chunk)
            best_value = best_index = None
            for i0, i1 in itertools.pairwise(bounds):
                # (g, F, n) with the points last: a max over the contiguous axis is about 2× faster.
                value, index = torch.matmul(weight, h[b0:b1, i0:i1].transpose(1, 2)).max(dim=2)
                if best_value is None:
                    best_value, best_index = value, index + i0
                else:
                    better = value > best_value
                    best_value = torch.where(better, value, best_value)
                    best_index = torch.where(better, index + i0, best_index)
            indices.append(best_index)
        return torch.cat(indices)
