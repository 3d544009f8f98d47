"""Base placements judged at selection: sets whose bases stage 1 cannot park rank last."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from collabot.grasping import Candidate, GraspPose, select_grasps
from collabot.planning.placement import base_position, placement_tiers
from collabot.scene import StaticBox, sample_scene
from collabot.scene.options import TaskConfig


def _rim(label: int, xy: tuple[float, float], inward: tuple[float, float], z: float = 0.75) -> Candidate:
    """A horizontal rim grasp at ``xy`` approaching along ``inward`` (object frame)."""
    approach = np.array([*inward, 0.0]) / np.linalg.norm(inward)
    closing = np.array([0.0, 0.0, 1.0])
    T = np.eye(4)
    T[:3, :3] = np.column_stack([approach, closing, np.cross(approach, closing)])
    T[:3, 3] = [*xy, z]
    return Candidate(label, GraspPose(T, 0.03, np.zeros((2, 3)), np.zeros((2, 3))), 0.3)


@pytest.fixture(scope="module")
def scene():
    task = TaskConfig(name="t", instruction="Move the table.", object={"family": "table", "top_length_m": 1.2,
                                                                         "top_width_m": 0.8})
    return sample_scene(task, 0)


def test_the_base_stands_behind_the_grip_point(scene):
    candidate = _rim(1, (0.6, 0.0), (-1.0, 0.0))
    expected = (scene.T_w_init @ np.array([0.6 + 0.6, 0.0, 0.75, 1.0]))[:2]
    np.testing.assert_allclose(base_position(candidate, scene.T_w_init, 0.6), expected, atol=1e-9)


def test_bases_too_close_together_or_to_a_box_are_not_admissible(scene):
    ends = [_rim(1, (0.6, 0.0), (-1.0, 0.0)), _rim(2, (-0.6, 0.0), (1.0, 0.0))]
    same_side = [_rim(3, (0.2, 0.4), (0.0, -1.0)), _rim(4, (-0.2, 0.4), (0.0, -1.0))]  # bases 0.4 m apart
    tiers = placement_tiers(scene, ends + same_side, 0.6)
    np.testing.assert_array_equal(tiers(np.array([[1, 2], [3, 4]])), [0, 2])
    # a box where robot 1's base would stand
    base = base_position(ends[0], scene.T_w_init, 0.6)
    boxed = replace(scene, obstacles=(StaticBox("crate", np.array([*base, 0.2]), np.array([0.2, 0.2, 0.2])),))
    assert placement_tiers(boxed, ends, 0.6)(np.array([[1, 2]]))[0] == 2


def test_a_base_shifted_sideways_makes_room_for_two_pinches_on_one_side(scene):
    """Two pinches on one side 0.74 m apart (a shelf board's front edge): straight behind them the
    bases stand too close; the second base shifted 0.3 m outwards (as grasp IK tries) fits."""
    pair = [_rim(1, (-0.37, 0.4), (0.0, -1.0)), _rim(2, (0.37, 0.4), (0.0, -1.0))]
    behind = [base_position(c, scene.T_w_init, 0.6) for c in pair]
    assert np.linalg.norm(behind[0] - behind[1]) == pytest.approx(0.74)
    shifted = base_position(pair[1], scene.T_w_init, 0.6, 0.3)
    assert np.linalg.norm(shifted - behind[0]) == pytest.approx(1.04)
    assert placement_tiers(scene, pair, 0.6)(np.array([[1, 2]]))[0] == 1  # after the sets that fit straight behind


def test_the_geometric_selector_ranks_admissible_sets_first(scene):
    ends = [_rim(1, (0.6, 0.0), (-1.0, 0.0)), _rim(2, (-0.6, 0.0), (1.0, 0.0))]  # spread 1.2 m: the best score
    sides = [_rim(3, (0.0, 0.4), (0.0, -1.0)), _rim(4, (0.0, -0.4), (0.0, 1.0))]  # spread 0.8 m
    candidates = ends + sides
    base = base_position(ends[0], scene.T_w_init, 0.6)
    boxed = replace(scene, obstacles=(StaticBox("crate", np.array([*base, 0.2]), np.array([0.2, 0.2, 0.2])),))
    plain = select_grasps("geometric", candidates, 2, np.zeros(3), np.random.default_rng(0))
    checked = select_grasps("geometric", candidates, 2, np.zeros(3), np.random.default_rng(0),
                            tiers=placement_tiers(boxed, candidates, 0.6))
    assert plain.labels == (1, 2) and checked.labels == (3, 4)
    # of the other sets only (1, 2) keeps the centre of mass near its grasps' line (an end and a side
    # leave it 0.33 m off: no fallback), and it puts robot 1 at the crate
    assert checked.alternatives == ((1, 2),) and plain.alternatives == ((3, 4),)
    # the random selector is a baseline: it does not look
    assert select_grasps("random", candidates, 2, np.zeros(3), np.random.default_rng(5)).labels == \
        select_grasps("random", candidates, 2, np.zeros(3), np.random.default_rng(5),
                      tiers=placement_tiers(boxed, candidates, 0.6)).labels


def test_a_base_for_a_pinch_from_above_stands_outside_the_object(scene):
    """A crate wall's pinch approaches straight down: the base stands out beyond the grip point."""
    T = np.eye(4)
    T[:3, :3] = np.column_stack([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])
    T[:3, 3] = [0.0, 0.3, 0.4]
    candidate = Candidate(1, GraspPose(T, 0.015, np.zeros((2, 3)), np.zeros((2, 3))), 0.3)
    expected = (scene.T_w_init @ np.array([0.0, 0.3 + 0.6, 0.4, 1.0]))[:2]
    np.testing.assert_allclose(base_position(candidate, scene.T_w_init, 0.6), expected, atol=1e-9)


def test_no_candidates_is_the_selectors_local_grasp_failure(scene):
    """A shelf whose cloud gave no collision-free candidate: the placement tiers are built (for
    nothing) and the selector refuses, naming the missing candidates; nothing crashes."""
    from collabot.errors import StageFailure

    tiers = placement_tiers(scene, [], 0.6)
    with pytest.raises(StageFailure, match="0 collision-free candidates for 2 robots"):
        select_grasps("geometric", [], 2, np.zeros(3), np.random.default_rng(0), tiers=tiers)



def test_a_base_the_carry_would_take_into_a_box_beside_the_goal_is_not_admissible(scene):
    """Clear at the start, but the formation carried to p_end puts robot 1's base in a box there:
    the set ranks with those that do not fit; the other end's set still fits straight behind."""
    from collabot.planning.placement import goal_clearance

    ends = [_rim(1, (0.6, 0.0), (-1.0, 0.0)), _rim(2, (-0.6, 0.0), (1.0, 0.0))]
    sides = [_rim(3, (0.0, 0.4), (0.0, -1.0)), _rim(4, (0.0, -0.4), (0.0, 1.0))]
    at_start = base_position(ends[0], scene.T_w_init, 0.6)
    motion = scene.T_w_end @ np.linalg.inv(scene.T_w_init)
    at_goal = motion[:2, :2] @ at_start + motion[:2, 3]
    boxed = replace(scene, obstacles=(StaticBox("crate", np.array([*at_goal, 0.2]), np.array([0.2, 0.2, 0.2])),))
    assert goal_clearance(boxed, at_start[None])[0] < 0 < goal_clearance(scene, at_start[None])[0]
    np.testing.assert_array_equal(placement_tiers(boxed, ends + sides, 0.6)(np.array([[1, 2], [3, 4]])), [2, 0])
    # a turned-over goal is no rigid floor motion: not judged here
    flipped = replace(boxed, T_w_end=boxed.T_w_end @ np.array([[1.0, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0],
                                                               [0, 0, 0, 1]]))
    assert goal_clearance(flipped, at_start[None])[0] == np.inf


def test_a_set_that_cannot_balance_the_object_ranks_after_one_that_can_whatever_their_tiers(scene):
    """Two pinches on one side fit their bases straight behind (tier 0) but leave the centre of mass
    0.4 m off their line: lifted, the table would turn about it. The ends' set balances it; with a
    box where its robot 1 would stand it cannot be parked (tier 2), and it still comes first, so
    that IK's refusal falls back to balanced sets instead of a plan that tips the table."""
    ends = [_rim(1, (0.6, 0.0), (-1.0, 0.0)), _rim(2, (-0.6, 0.0), (1.0, 0.0))]
    one_side = [_rim(3, (0.5, 0.4), (0.0, -1.0)), _rim(4, (-0.5, 0.4), (0.0, -1.0))]
    candidates = ends + one_side
    base = base_position(ends[0], scene.T_w_init, 0.6)
    boxed = replace(scene, obstacles=(StaticBox("crate", np.array([*base, 0.2]), np.array([0.2, 0.2, 0.2])),))
    tiers = placement_tiers(boxed, candidates, 0.6)
    np.testing.assert_array_equal(tiers(np.array([[1, 2], [3, 4]])), [2, 0])
    chosen = select_grasps("geometric", candidates, 2, np.zeros(3), np.random.default_rng(0), tiers=tiers)
    assert chosen.labels == (1, 2) and (3, 4) not in chosen.alternatives


def test_a_balanced_set_ranks_before_an_unbalanced_one_unless_its_bases_cannot_be_parked():
    """The ends' line passes through the centre of mass; a parallel pair's 8 cm from it, within reach
    but not balanced (the object would roll about the line as it is carried). The balanced set comes
    first even when its bases only fit shifted sideways (tier 1), not when they do not fit (tier 2)."""
    ends = [_rim(1, (0.6, 0.0), (-1.0, 0.0)), _rim(2, (-0.6, 0.0), (1.0, 0.0))]
    off = [_rim(3, (0.6, 0.08), (-1.0, 0.0)), _rim(4, (-0.6, 0.08), (1.0, 0.0))]

    def tiers_of(balanced_tier: int):
        table = {(1, 2): balanced_tier, (3, 4): 0}
        return lambda sets: np.array([table.get(tuple(int(k) for k in row), 2) for row in sets])

    for balanced_tier, expected in ((0, (1, 2)), (1, (1, 2)), (2, (3, 4))):
        chosen = select_grasps("geometric", ends + off, 2, np.zeros(3), np.random.default_rng(0),
                               tiers=tiers_of(balanced_tier))
        assert chosen.labels == expected, balanced_tier
