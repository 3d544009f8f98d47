"""The centre of mass a selector gets from the cloud: a desk's pedestal placed by its family model."""

from __future__ import annotations

import numpy as np
import pytest

from collabot.grasping.candidates import estimate_center_of_mass
from collabot.objects import family_ranges, sample_family
from collabot.perception import PointCloud
from collabot.perception.cloud import sample_object_cloud


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_a_desks_centre_of_mass_is_found_at_its_pedestals_end(seed):
    desk = sample_family("desk", np.random.default_rng(seed))
    cloud = sample_object_cloud(desk, np.eye(4), 20000, 0.002, np.random.default_rng(seed))
    outline_only = estimate_center_of_mass(cloud, np.eye(4))
    estimate = estimate_center_of_mass(cloud, np.eye(4), desk_ranges=family_ranges("desk"))
    true = desk.center_of_mass
    assert abs(true[0]) > 0.15  # the pedestal moves it well off the top's centre, which the outline gives
    assert abs(outline_only[0]) < 0.03
    assert np.linalg.norm(estimate[:2] - true[:2]) < 0.03


def test_a_desk_whose_underside_is_unseen_keeps_the_outlines_centre():
    desk = sample_family("desk", np.random.default_rng(0))
    cloud = sample_object_cloud(desk, np.eye(4), 20000, 0.0, np.random.default_rng(0))
    top_only = cloud.points[:, 2] > desk.params["height_m"] - 0.05
    seen = PointCloud(cloud.points[top_only], cloud.normals[top_only], cloud.view_ids[top_only], "mesh")
    estimate = estimate_center_of_mass(seen, np.eye(4), desk_ranges=family_ranges("desk"))
    assert abs(estimate[0]) < 0.03
