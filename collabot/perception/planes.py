"""Deterministic RANSAC plane fitting.

open3d's ``segment_plane`` draws from a process-wide generator, so its answer depends on what ran
before it in the same process: an episode segmented after another would not match the same
episode run alone. This fit draws from its own seeded generator, vectorised over hypotheses.
"""

from __future__ import annotations

import numpy as np


def fit_plane(points: np.ndarray, threshold: float, iterations: int = 200,
              seed: int = 0) -> tuple[np.ndarray, float, np.ndarray]:
    """The plane n·x + d = 0 with most points within ``threshold`` [m], refined on its inliers.

    Args:
        points: (M, 3), M >= 3.
        threshold: inlier distance [m].
        iterations: random 3-point hypotheses tried.
        seed: the generator's seed (same points and seed → same plane).

    Returns:
        Unit normal (3,), offset d, and the inliers' indices (sorted).
    """
    rng = np.random.default_rng(seed)
    picks = np.stack([rng.choice(len(points), size=3, replace=False) for _ in range(iterations)])
    a, b, c = points[picks[:, 0]], points[picks[:, 1]], points[picks[:, 2]]
    normals = np.cross(b - a, c - a)
    norms = np.linalg.norm(normals, axis=1)
    ok = norms > 1e-9
    normals, a = normals[ok] / norms[ok, None], a[ok]
    offsets = -np.einsum("ij,ij->i", normals, a)
    best, best_count = 0, -1
    for start in range(0, len(normals), 32):  # chunks bound the (hypotheses × points) distance matrix
        distance = np.abs(points @ normals[start:start + 32].T + offsets[start:start + 32])
        counts = (distance < threshold).sum(axis=0)
        if counts.max() > best_count:
            best, best_count = start + int(counts.argmax()), int(counts.max())
    normal, offset = normals[best], offsets[best]
    inliers = np.flatnonzero(np.abs(points @ normal + offset) < threshold)
    # least-squares refinement: the inliers' principal plane
    center = points[inliers].mean(axis=0)
    refined = np.linalg.svd(points[inliers] - center, full_matrices=False)[2][-1]
    refined = refined if refined @ normal >= 0 else -refined
    offset = -float(refined @ center)
    return refined, offset, np.flatnonzero(np.abs(points @ refined + offset) < threshold)
