"""Reading format-tagged torch checkpoints (LoGNet, the Diffusion Policy): each stores a
``format`` tag beside its config and weights, so a file of another kind is refused by name
rather than half-loaded."""

from __future__ import annotations

from pathlib import Path

import torch

from collabot.errors import ArtifactError


def read_payload(path: Path, format_tag: str, what: str, device: str | torch.device = "cpu") -> dict:
    """The payload of ``path``, loaded weights-only (no pickled code runs).

    Raises:
        ArtifactError: the file is missing, unreadable or not a ``format_tag`` checkpoint; the
            message names the file and ``what`` it should have held.
    """
    if not path.is_file():
        raise ArtifactError(f"{path}: {what} checkpoint not found")
    try:
        payload = torch.load(path, map_location=device, weights_only=True)
    except Exception as error:
        raise ArtifactError(f"{path}: unreadable {what} checkpoint ({type(error).__name__}: {error})") from error
    if not isinstance(payload, dict) or payload.get("format") != format_tag:
        found = payload.get("format") if isinstance(payload, dict) else type(payload).__name__
        raise ArtifactError(f"{path}: not a {format_tag} checkpoint (found {found!r})")
    return payload
