"""The geometric segmenter's size prior, derived from the task's object: it admits every object the
task can draw, resting as the task says."""

from __future__ import annotations

import numpy as np
import pytest

from collabot.objects import FAMILIES, sample_family
from collabot.objects.options import LibraryObject, TableFamily
from collabot.perception.options import PerceptionOptions
from collabot.perception.size_prior import resting_size, size_prior
from collabot.pipeline.steps import perceive
from collabot.scene import sample_scene
from collabot.scene.options import StartPose, TaskConfig
from collabot.sim.options import SimOptions


def test_a_tipped_box_reaches_as_trigonometry_says():
    bounds = np.array([[-0.6, -0.4, 0.0], [0.6, 0.4, 0.75]])
    tilt = np.radians(30.0)
    top, narrow, wide = resting_size(bounds, tilt)
    assert top == pytest.approx(0.8 * np.sin(tilt) + 0.75 * np.cos(tilt))
    assert wide == pytest.approx(1.2)
    assert narrow == pytest.approx(0.8 * np.cos(tilt) + 0.75 * np.sin(tilt))
    assert resting_size(bounds, 0.0) == pytest.approx((0.75, 0.8, 1.2))


def _seen_size(vertices: np.ndarray) -> tuple[float, float, float]:
    spans = np.ptp(vertices[:, :2], axis=0)
    return float(vertices[:, 2].max()), float(spans.min()), float(spans.max())


@pytest.mark.parametrize("family", sorted(FAMILIES))
def test_the_prior_admits_every_draw_of_a_family(family):
    prior = size_prior(LibraryObject(family=family), StartPose())
    rng = np.random.default_rng(1)
    for _ in range(15):
        top, narrow, wide = _seen_size(sample_family(family, rng).mesh().vertices)
        assert prior.admits(top, wide) and prior.extent[0] <= narrow, (top, narrow, wide, prior)
    assert prior.on_legs == (family not in ("cabinet", "shelf", "crate", "desk"))


def test_the_prior_follows_the_tilted_start_and_a_table_sized_for_six():
    tilted = TaskConfig(name="tilted", instruction="Stand the table upright.",
                        start={"tilt_deg": [20.0, 35.0]})
    prior = size_prior(tilted.object, tilted.start)
    for seed in range(6):
        scene = sample_scene(tilted, seed)
        vertices = scene.object.mesh().vertices @ scene.T_w_init[:3, :3].T + scene.T_w_init[:3, 3]
        top, narrow, wide = _seen_size(vertices)
        assert prior.admits(top, wide) and prior.extent[0] <= narrow, (seed, top, wide, prior)
    # upright, the tilted table's top would be below that prior: the start pose matters
    assert not prior.admits(0.75, 1.2)
    six = TableFamily(top_length_m=[3.0, 3.2], top_width_m=[1.0, 1.1], mass_kg=[23.0, 25.0])
    assert size_prior(six, StartPose()).admits(0.75, 3.1)


@pytest.mark.slow
@pytest.mark.parametrize("family", ["armchair", "bench", "cabinet", "crate", "desk", "shelf", "stool"])
def test_the_geometric_segmenter_finds_families_beyond_table_and_chair(family):
    """Camera perception of a family the first priors did not cover passes the perception checks
    (cloud on the object, centre within 10 cm) with masks close to the simulator's."""
    task = TaskConfig(name=family, instruction=f"Move the {FAMILIES[family].category}.", num_robots=3,
                      num_candidates=15, object={"family": family})
    scene = sample_scene(task, 1000)
    report = perceive(scene, task.object, task.start, task.robot, PerceptionOptions(segmenter="geometric"),
                      SimOptions()).report
    assert np.mean(report.iou) > 0.8, report.iou
