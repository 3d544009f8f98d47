"""Fixed-size point sets: the one resampling rule training crops and inference crops share."""

from __future__ import annotations

import numpy as np


def resample_indices(count: int, size: int, rng: np.random.Generator) -> np.ndarray:
    """Indices of ``size`` of ``count`` points: without repetition when possible, else all plus random repeats."""
    if count >= size:
        return rng.choice(count, size=size, replace=False)
    return np.concatenate([rng.permutation(count), rng.choice(count, size=size - count, replace=True)])
