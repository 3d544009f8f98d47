"""Edge-grasp candidates, the gripper model, selectors and balance refinement."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from collabot.errors import StageFailure
from collabot.geometry import invert_transform, make_transform, rotation_from_approach_closing
from collabot.grasping import ROBOTIQ_2F85, SELECTORS, Candidate, generate_edge_candidates, select_grasps
from collabot.grasping.grasp import GraspPose
from collabot.grasping.refine import refine_for_balance
from collabot.grasping.selectors import hull_distance, register
from collabot.perception import PointCloud


@pytest.fixture(scope="module")
def candidates(scene, cloud):
    return generate_edge_candidates(cloud, scene.T_w_init, ROBOTIQ_2F85, 10, 0.05, 0.02, 0.5)


def test_candidates_pinch_the_top_slab_from_its_rim(scene, candidates):
    params = scene.object.params
    height, thickness = params["height_m"], params["top_thickness_m"]
    half = np.array([params["top_length_m"], params["top_width_m"]]) / 2
    assert len(candidates) == 10
    assert [c.label for c in candidates] == list(range(1, 11))
    for c in candidates:
        g = c.grasp
        assert abs(g.approach[2]) < 1e-9 and g.closing @ [0, 0, 1] == pytest.approx(1.0)
        assert g.T_o_g[2, 3] == pytest.approx(height - thickness / 2, abs=0.004)
        assert g.width == pytest.approx(thickness, abs=0.004) and g.width < ROBOTIQ_2F85.stroke
        # the grasp point lies 2 cm inside the rim, and the approach points inwards
        axis = int(np.argmax(np.abs(g.approach[:2])))
        rim_gap = half[axis] - abs(g.T_o_g[axis, 3])
        assert rim_gap == pytest.approx(0.02, abs=0.006)
        assert g.approach[:2] @ g.T_o_g[:2, 3] < 0
        np.testing.assert_allclose(g.normals[0], -g.normals[1], atol=0.2)
        assert c.edge_margin >= 0


def test_candidates_are_collision_free_against_the_cloud(scene, cloud, candidates):
    for c in candidates:
        T_g_w = invert_transform(scene.T_w_init @ c.grasp.T_o_g)
        local = cloud.points @ T_g_w[:3, :3].T + T_g_w[:3, 3]
        assert not ROBOTIQ_2F85.collides(local)


def test_gripper_model_detects_points_between_open_fingers_as_free():
    between = np.array([[0.0, 0.0, 0.0], [0.0, 0.03, 0.0]])
    assert not ROBOTIQ_2F85.collides(between)
    inside_finger = np.array([[-0.01, ROBOTIQ_2F85.stroke / 2 + 0.005, 0.0]])
    assert ROBOTIQ_2F85.collides(inside_finger)
    inside_palm = np.array([[-0.1, 0.0, 0.0]])
    assert ROBOTIQ_2F85.collides(inside_palm)


def test_cloud_without_an_upward_face_is_a_local_grasp_failure_for_the_rim_alone(scene):
    points = np.random.default_rng(0).normal(size=(100, 3))
    normals = np.tile([1.0, 0.0, 0.0], (100, 1))
    with pytest.raises(StageFailure) as failure:
        generate_edge_candidates(PointCloud(points, normals, np.zeros(100), "mesh"), scene.T_w_init,
                                 ROBOTIQ_2F85, 10, 0.05, 0.02, 0.5, edges="rim")
    assert failure.value.category == "local_grasp"
    # with the thin edges as well, a cloud with no top is searched further (a blob has no edge)
    assert generate_edge_candidates(PointCloud(points, normals, np.zeros(100), "mesh"), scene.T_w_init,
                                    ROBOTIQ_2F85, 10, 0.05, 0.02, 0.5) == []


def test_hull_distance_against_brute_force():
    rng = np.random.default_rng(2)
    square = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float)
    assert hull_distance(np.array([0.5, 0.5]), square) == 0.0
    assert hull_distance(np.array([2.0, 0.5]), square) == pytest.approx(1.0)
    segment = np.array([[0.0, 0.0], [1.0, 0.0]])
    for point in rng.uniform(-1, 2, size=(50, 2)):
        # brute force: densely sampled segment
        samples = np.linspace(0, 1, 20001)[:, None] * segment[1]
        expected = np.min(np.linalg.norm(samples - point, axis=1))
        assert hull_distance(point, segment) == pytest.approx(expected, abs=1e-4)


def _candidate(label: int, xy: tuple[float, float], margin: float = 0.3) -> Candidate:
    T = np.eye(4)
    T[:3, :3] = np.column_stack([[1.0, 0, 0], [0, 0, 1.0], [0, -1.0, 0]])
    T[:2, 3] = xy
    return Candidate(label, GraspPose(T, 0.03, np.zeros((2, 3)), np.zeros((2, 3))), margin)


def test_geometric_selector_puts_the_centre_of_mass_between_the_grasps():
    cands = [_candidate(1, (0.5, 0.0)), _candidate(2, (-0.5, 0.005)), _candidate(3, (0.5, 0.3)),
             _candidate(4, (0.45, -0.3)), _candidate(5, (-0.5, 0.1))]
    selection = select_grasps("geometric", cands, 2, np.zeros(3), np.random.default_rng(0))
    assert set(selection.labels) == {1, 2}
    assert selection.selector == "geometric" and selection.parse_status == "ok"


def test_random_selector_is_seeded_and_distinct():
    cands = [_candidate(k, (k * 0.1, 0.0)) for k in range(1, 11)]
    a = select_grasps("random", cands, 3, np.zeros(3), np.random.default_rng(4))
    b = select_grasps("random", cands, 3, np.zeros(3), np.random.default_rng(4))
    assert a.labels == b.labels and len(set(a.labels)) == 3


def test_selector_registry_rejects_duplicates_and_lists_names():
    with pytest.raises(ValueError, match="already registered"):
        register("geometric")(lambda *args: None)
    with pytest.raises(KeyError, match="available: geometric, optimal, random"):
        select_grasps("oracle", [], 2, np.zeros(3), np.random.default_rng(0))
    assert set(SELECTORS) >= {"geometric", "optimal", "random"}


def test_too_few_candidates_is_a_local_grasp_failure():
    with pytest.raises(StageFailure) as failure:
        select_grasps("geometric", [_candidate(1, (0, 0))], 2, np.zeros(3), np.random.default_rng(0))
    assert failure.value.category == "local_grasp"


def test_refinement_centres_the_mass_on_the_grasp_line(scene, cloud, candidates):
    com = scene.object.center_of_mass
    worst_pair = max(itertools.combinations(candidates, 2),
                     key=lambda p: -hull_distance(com[:2], np.array([c.grasp.T_o_g[:2, 3] for c in p]))
                     if np.linalg.norm(p[0].grasp.T_o_g[:2, 3] - p[1].grasp.T_o_g[:2, 3]) > 0.8 else -1e9)
    grasps = [c.grasp for c in worst_pair]
    before = hull_distance(com[:2], np.array([g.T_o_g[:2, 3] for g in grasps]))
    refined = refine_for_balance(grasps, cloud, scene.T_w_init, com, ROBOTIQ_2F85, 0.5)
    after = hull_distance(com[:2], np.array([g.T_o_g[:2, 3] for g in refined]))
    assert after <= before
    assert after < 0.006
    for g, r in zip(grasps, refined, strict=True):
        assert np.linalg.norm(g.T_o_g[:3, 3] - r.T_o_g[:3, 3]) <= 0.06 * np.sqrt(2) + 1e-9


def test_optimal_selector_has_the_lowest_f_max(scene, candidates):
    """Checked, not assumed: no other selector's label set needs smaller contact forces."""
    from collabot.grasping.metrics import evaluate_grasps

    com = scene.object.center_of_mass
    by_label = {c.label: c for c in candidates}

    def f_max(selection) -> float:
        return evaluate_grasps([by_label[label].grasp for label in selection.labels], com, 1.0, 0.5).f_max

    optimal = select_grasps("optimal", candidates, 3, com, np.random.default_rng(0))
    assert optimal.selector == "optimal" and len(set(optimal.labels)) == 3
    for name in ("geometric", "random"):
        other = select_grasps(name, candidates, 3, com, np.random.default_rng(1))
        assert f_max(optimal) <= f_max(other) + 1e-9
    every = [evaluate_grasps([c.grasp for c in subset], com, 1.0, 0.5).f_max
             for subset in itertools.combinations(candidates, 3)]
    assert f_max(optimal) == pytest.approx(np.nanmin(every))


def test_a_gripper_inside_the_object_collides_with_its_cloud(scene, cloud):
    """The middle of the table top: the palm and fingers would sit inside the slab's points."""
    top = scene.object.params["height_m"] - scene.object.params["top_thickness_m"] / 2
    T_w_g = make_transform(rotation_from_approach_closing(np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0])),
                           np.array([0.0, 0.0, top]))
    local = (cloud.points - T_w_g[:3, 3]) @ T_w_g[:3, :3]
    assert ROBOTIQ_2F85.collides(local)


@pytest.mark.parametrize("name", ["geometric", "optimal", "random"])
def test_selections_carry_distinct_next_best_sets_for_the_planner(name, scene, candidates):
    from collabot.grasping.metrics import evaluate_grasps
    from collabot.grasping.selectors import geometric_score

    com = scene.object.center_of_mass
    selection = select_grasps(name, candidates, 2, com, np.random.default_rng(0))
    sets = [selection.labels, *selection.alternatives]
    assert len(set(sets)) == len(sets)
    by_label = {c.label: c for c in candidates}
    if name == "geometric":  # the two next-best, and a set without each of the best set's grasps
        assert 2 <= len(selection.alternatives) <= 4
        assert all(any(label not in other for other in selection.alternatives) for label in selection.labels)
        scores = [geometric_score([by_label[k] for k in labels], com) for labels in sets]
        assert scores == sorted(scores, reverse=True)
    else:
        assert len(selection.alternatives) == 2
    if name == "optimal":
        forces = [evaluate_grasps([by_label[k].grasp for k in labels], com, 1.0, 0.5).f_max for labels in sets]
        assert forces == sorted(forces)


def test_the_optimal_selector_with_a_carry_load_minimises_the_carry_aware_f_max(scene, candidates):
    """With acceleration bounds the optimal selector ranks by the worst f_max over the carry's
    corners (``candidates_carry_load``), and its figure is at least the one at rest."""
    from collabot.grasping.metrics import evaluate_grasps
    from collabot.grasping.options import CarryOptions
    from collabot.grasping.selectors import candidates_carry_load

    com = scene.object.center_of_mass
    carry = CarryOptions(acceleration_mps2=2.0, angular_acceleration_radps2=2.0)
    load = candidates_carry_load(candidates, com, carry)
    assert load is not None and 0.3 < load.gyration_radius_m < 1.5
    chosen = select_grasps("optimal", candidates, 2, com, np.random.default_rng(0), carry=carry)
    at_rest = select_grasps("optimal", candidates, 2, com, np.random.default_rng(0))
    assert -chosen.score >= -at_rest.score
    every = [evaluate_grasps([c.grasp for c in subset], com, 1.0, 0.5, carry=load).f_max
             for subset in itertools.combinations(candidates, 2)]
    assert -chosen.score == pytest.approx(np.nanmin(every))


def test_the_fallback_pool_holds_a_set_without_each_grasp_and_pair_of_the_best():
    """Six robots: the ranking's top sets all share grasps 0 and 1 (they vary one grasp at a time),
    so a failure blaming that pair would leave the planner nothing; the pool adds the best set
    without it, and without each single grasp, in ranking order and once each."""
    from collabot.grasping.selectors import fallback_pool

    ranked = np.array(list(itertools.combinations(range(12), 6)))
    best = (0, 1, 2, 3, 4, 5)
    pool = [tuple(row) for row in fallback_pool(best, ranked[1:], 3)]
    assert pool[:3] == [tuple(row) for row in ranked[1:4]]
    assert len(pool) == len(set(pool)) and pool == sorted(pool)  # ranking order: lexicographic here
    for size in (1, 2):
        for blamed in itertools.combinations(best, size):
            assert any(not set(blamed) <= set(labels) for labels in pool), blamed
    np.testing.assert_array_equal(fallback_pool(best, ranked[1:3], 5), ranked[1:3])  # a short ranking: all


@pytest.mark.parametrize("num_robots", [1, 2, 3, 6])
def test_the_vectorised_scores_are_the_set_by_set_ones(num_robots):
    """``geometric_scores`` and ``hull_distances`` against ``geometric_score`` and ``hull_distance``
    on random candidates, the centre of mass inside some hulls and outside others."""
    from types import SimpleNamespace

    from collabot.grasping.selectors import geometric_score, geometric_scores, hull_distances

    rng = np.random.default_rng(num_robots)
    candidates = []
    for label in range(9):
        closing = rng.normal(size=3)
        T = np.eye(4)
        T[:3, 3] = rng.uniform(-0.8, 0.8, 3)
        grasp = SimpleNamespace(T_o_g=T, closing=closing / np.linalg.norm(closing))
        candidates.append(SimpleNamespace(label=label, grasp=grasp, edge_margin=float(rng.uniform(0.0, 0.3))))
    combos = np.array(list(itertools.combinations(range(9), num_robots)))
    com = np.array([0.1, -0.05, 0.3])
    expected = [geometric_score([candidates[k] for k in row], com) for row in combos]
    centers = np.array([c.grasp.T_o_g[:2, 3] for c in candidates])
    distances = hull_distances(com[:2], centers[combos])
    np.testing.assert_allclose(geometric_scores(candidates, combos, distances), expected, rtol=0, atol=1e-12)
    np.testing.assert_allclose(distances, [hull_distance(com[:2], centers[row]) for row in combos], atol=1e-12)
    if num_robots >= 3:
        assert (distances == 0).any() and (distances > 0).any()
