"""Checkpoints: a policy's config and weights (normalisers included) in one format-tagged torch file.

One module owns the format tag and both directions, so what ``policy_bytes`` writes is what
``load_policy`` reads; only tensors and primitives are stored (``torch.load(weights_only=True)``).
"""

from __future__ import annotations

import io
from pathlib import Path

import torch
from pydantic import ValidationError

from collabot.artifacts import atomic_write_bytes
from collabot.baselines.diffusion_policy.configuration import DiffusionPolicyConfig
from collabot.baselines.diffusion_policy.policy import DiffusionPolicy
from collabot.checkpoints import read_payload
from collabot.errors import ArtifactError, ConfigError

CHECKPOINT_FORMAT = "collabot.diffusion_policy/1"


def policy_bytes(policy: DiffusionPolicy) -> bytes:
    """The checkpoint of ``policy`` (config and weights, normalisers included) as bytes.

    Only tensors and primitives are stored, so ``torch.load(weights_only=True)`` reads it back.
    """
    payload = {
        "format": CHECKPOINT_FORMAT,
        "config": policy.config.to_dict(),
        "state_dict": {name: tensor.detach().cpu() for name, tensor in policy.state_dict().items()},
    }
    buffer = io.BytesIO()
    torch.save(payload, buffer)
    return buffer.getvalue()


def save_policy(path: Path | str, policy: DiffusionPolicy) -> Path:
    """Write ``policy_bytes(policy)`` to ``path`` atomically (a crash never leaves a truncated checkpoint).

    Returns:
        ``path`` as a ``Path``.
    """
    return atomic_write_bytes(Path(path), policy_bytes(policy))


def load_policy(path: Path | str, device: str | torch.device = "cpu") -> DiffusionPolicy:
    """Rebuild a policy from ``save_policy``'s file, in eval mode on ``device``.

    Raises:
        ArtifactError: the file is missing, unreadable, not a Diffusion Policy checkpoint, or its
            weights do not fit its config; the message names the file.
    """
    path = Path(path)
    payload = read_payload(path, CHECKPOINT_FORMAT, "Diffusion Policy", device)
    try:
        policy = DiffusionPolicy(DiffusionPolicyConfig.model_validate(payload["config"]))
        policy.load_state_dict(payload["state_dict"])
    except (KeyError, TypeError, ValidationError, ConfigError, RuntimeError) as error:
        raise ArtifactError(f"{path}: checkpoint does not fit a DiffusionPolicy ({type(error).__name__}: {error})") \
            from error
    return policy.to(device).eval()
