"""k-medoids against brute force on small inputs."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from collabot.grasping.kmedoids import assignment_cost, k_medoids


@pytest.mark.parametrize("seed", range(12))
def test_matches_the_brute_force_optimum(seed):
    rng = np.random.default_rng(seed)
    points = rng.uniform(-1, 1, size=(int(rng.integers(6, 11)), 3))
    k = int(rng.integers(2, 4))
    medoids, cost = k_medoids(points, k)
    best = min(assignment_cost(points, np.array(s)) for s in itertools.combinations(range(len(points)), k))
    assert cost == pytest.approx(best, rel=1e-9)
    assert cost == pytest.approx(assignment_cost(points, medoids))
    assert len(set(medoids.tolist())) == k


def test_separated_clusters_get_one_medoid_each_and_runs_are_deterministic():
    rng = np.random.default_rng(0)
    centers = np.array([[0, 0, 0], [5, 0, 0], [0, 5, 0]], dtype=float)
    points = np.concatenate([c + 0.1 * rng.normal(size=(20, 3)) for c in centers])
    medoids, _ = k_medoids(points, 3)
    assert sorted(medoids // 20) == [0, 1, 2]
    np.testing.assert_array_equal(medoids, k_medoids(points, 3)[0])


def test_k_not_below_the_point_count_returns_every_point():
    points = np.zeros((3, 2))
    medoids, cost = k_medoids(points, 5)
    assert medoids.tolist() == [0, 1, 2] and cost == 0.0
