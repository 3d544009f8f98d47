"""What a task and an experiment entry may say beyond the Table III tasks: explicit episode seeds,
a family's mass, and the motion constraints the rollout is judged by."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from collabot.config import load_experiment
from collabot.errors import ConfigError
from collabot.experiment_options import TaskEntry
from collabot.objects import sample_family
from collabot.objects.families import with_mass
from collabot.pipeline.summary import task_constraints
from collabot.scene import experiment_seeds, sample_scene
from collabot.scene.options import TaskConfig

SMOKE = Path(__file__).resolve().parents[1] / "configs" / "experiments" / "smoke.yaml"


def _refused(*overrides: str) -> ConfigError:
    with pytest.raises(ConfigError) as error:
        load_experiment(SMOKE, list(overrides))
    return error.value


def test_listed_seeds_are_the_episodes_scene_seeds():
    config = load_experiment(SMOKE, ["tasks.0.seeds=[11, 5, 2026]"])
    entry = config.tasks[0]
    assert entry.episodes == 3
    assert [entry.episode_seeds(config.seed, 0, k)[0] for k in range(3)] == [11, 5, 2026]
    # unlisted, they derive from the experiment's seed as before
    plain = load_experiment(SMOKE).tasks[0]
    assert plain.episode_seeds(7, 0, 1) == experiment_seeds(7, 0, 1, plain.instances)


@pytest.mark.parametrize(("overrides", "field", "message"), [
    (["tasks.0.seeds=[3, 4, 3]"], "tasks.0.seeds", "repeats"),
    (["tasks.0.seeds=[1, 2]"], "tasks.0.episodes", "3 episodes but 2 seeds"),  # smoke.yaml: 3 episodes
    (["tasks.0.seeds=[1, -1, 2]"], "tasks.0.seeds.1", "greater than or equal to 0"),
    (["tasks.0.seeds=[]"], "tasks.0.seeds", "at least 1"),
])
def test_bad_seed_lists_are_one_line_naming_the_field(overrides, field, message):
    error = _refused(*overrides)
    assert error.field == field and message in str(error), str(error)


def test_a_family_given_by_mass_weighs_a_draw_of_the_range():
    task = TaskConfig(name="heavy", instruction="Move the bench.",
                      object={"family": "bench", "mass_kg": [14.0, 16.0]})
    masses = [sample_scene(task, seed).object.mass for seed in range(6)]
    assert all(14.0 <= m <= 16.0 for m in masses) and np.ptp(masses) > 0.1
    light = sample_family("bench", np.random.default_rng(0))
    heavy = with_mass(light, "bench", 3.0 * light.mass)
    assert heavy.mass == pytest.approx(3.0 * light.mass, rel=1e-9)
    assert heavy.params["density_kg_m3"] == pytest.approx(3.0 * light.params["density_kg_m3"])
    np.testing.assert_allclose(heavy.center_of_mass, light.center_of_mass, atol=1e-9)
    assert heavy.id != light.id  # a different object for every cache key


def test_mass_and_density_together_are_refused():
    error = _refused("tasks.0.task.object={family: bench, mass_kg: [5, 6], ranges: {density_kg_m3: [600, 700]}}")
    assert error.field == "tasks.0.task.object.mass_kg" and "not both" in str(error)


def test_the_task_file_sets_the_tilt_limit_the_rollout_is_judged_by():
    level = TaskConfig(name="t", instruction="Move the table to the goal.")
    assert task_constraints(level).keep_level and task_constraints(level).tilt_tolerance_deg == 10.0
    said = TaskConfig(name="t", instruction="Move the table, keep it level within 4 degrees.")
    assert task_constraints(said).tilt_tolerance_deg == 4.0
    strict = TaskConfig(name="t", instruction="Move the table.", constraints={"tilt_limit_deg": 5.0})
    assert task_constraints(strict).keep_level and task_constraints(strict).tilt_tolerance_deg == 5.0
    free = TaskConfig(name="t", instruction="Move the table.", constraints={"keep_level": False})
    assert not task_constraints(free).keep_level
    # a tilt limit asks for a level carry even where the words stand the object up
    upright = TaskConfig(name="t", instruction="Stand the table upright.", constraints={"tilt_limit_deg": 20.0})
    assert task_constraints(upright).keep_level and task_constraints(upright).tilt_tolerance_deg == 20.0


@pytest.mark.parametrize(("overrides", "field", "message"), [
    (["tasks.0.task.constraints={keep_level: false, tilt_limit_deg: 5}"], "tasks.0.task.constraints.tilt_limit_deg",
     "level carry"),
    (["tasks.0.task.constraints.tilt_limit_deg=90"], "tasks.0.task.constraints.tilt_limit_deg", "less than 90"),
    (["tasks.0.task.motion.flip_deg=90", "tasks.0.task.constraints.keep_level=true"],
     "tasks.0.task.constraints.keep_level", "cannot be carried level"),
])
def test_contradictory_constraints_are_refused(overrides, field, message):
    error = _refused(*overrides)
    assert error.field == field and message in str(error), str(error)


def test_an_entry_without_seeds_keeps_its_episode_count():
    assert TaskEntry(task=TaskConfig(name="t", instruction="Move the table."), episodes=4).episodes == 4
