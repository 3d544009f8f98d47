"""Which torch device a training or inference run uses, by the same rule everywhere."""

from __future__ import annotations

import torch

from collabot.errors import ConfigError


def select_device(choice: str) -> torch.device:
    """``auto`` takes a CUDA GPU when one is present; asking for ``cuda`` without one is a config error."""
    if choice not in ("auto", "cuda", "cpu"):
        raise ConfigError(f"device: must be auto, cuda or cpu, got {choice!r}")
    if choice == "cuda" and not torch.cuda.is_available():
        raise ConfigError("device: cuda requested but no CUDA GPU is available")
    return torch.device("cuda" if choice in ("auto", "cuda") and torch.cuda.is_available() else "cpu")
