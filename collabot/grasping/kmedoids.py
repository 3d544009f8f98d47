"""k-medoids (PAM: greedy BUILD, then best-improvement SWAP), written here because the packaged
implementations are GPL-licensed or fail under NumPy 2.

Deterministic: BUILD starts from the point with the smallest total distance and ties resolve to
the lowest index, so the same points always give the same medoids.
"""

from __future__ import annotations

import numpy as np


def k_medoids(points: np.ndarray, k: int, max_swaps: int = 100) -> tuple[np.ndarray, float]:
    """Medoid indices (k,) into (M, d) ``points`` minimising the summed distance to the nearest medoid.

    Returns:
        (medoids, cost): indices in BUILD order refined by SWAP, and the total distance [m].
    """
    count = len(points)
    if k >= count:
        return np.arange(count), 0.0
    distance = np.linalg.norm(points[:, None] - points[None], axis=2)
    medoids = [int(np.argmin(distance.sum(axis=1)))]
    nearest = distance[medoids[0]].copy()
    while len(medoids) < k:
        gains = np.maximum(nearest[None] - distance, 0.0).sum(axis=1)
        gains[medoids] = -1.0
        chosen = int(np.argmax(gains))
        medoids.append(chosen)
        nearest = np.minimum(nearest, distance[chosen])
    cost = float(nearest.sum())
    for _ in range(max_swaps):
        best_cost, best_swap = cost, None
        for slot in range(k):
            others = [m for j, m in enumerate(medoids) if j != slot]
            base = distance[others].min(axis=0)
            for candidate in range(count):
                if candidate in medoids:
                    continue
                trial = float(np.minimum(base, distance[candidate]).sum())
                if trial < best_cost - 1e-12:
                    best_cost, best_swap = trial, (slot, candidate)
        if best_swap is None:
            break
        medoids[best_swap[0]] = best_swap[1]
        cost = best_cost
    return np.array(medoids), cost


def assignment_cost(points: np.ndarray, medoids: np.ndarray) -> float:
    """Summed distance of every point to its nearest medoid."""
    return float(np.linalg.norm(points[:, None] - points[medoids][None], axis=2).min(axis=1).sum())
