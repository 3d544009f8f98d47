"""Bad physical values and impossible scenes are refused when a config is loaded: one ConfigError
naming the file and the field, before Prefect starts or anything is written."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from cli_runner import ROOT, CliRunner

from collabot.config import load_run_config, load_task
from collabot.errors import ConfigError
from collabot.objects import FAMILIES, sample_family
from collabot.objects.options import LibraryObject
from collabot.scene import ROOM_HALF_M, sample_scene

SMOKE = ROOT / "configs" / "experiments" / "smoke.yaml"  # one TABLE-2 task, geometric segmenter
TABLE1 = ROOT / "configs" / "experiments" / "table1.yaml"  # a grasp-selection config: scenes, not tasks
SMALL_DATASET = ROOT / "configs" / "datasets" / "small.yaml"
ALIGN = ROOT / "configs" / "tasks" / "align.yaml"  # a chair set down beside a fixture table
CONFIGS = sorted(path for path in (ROOT / "configs").rglob("*.yaml") if path.parent.name != "vlm")


def _refused(path: Path, *overrides: str) -> ConfigError:
    with pytest.raises(ConfigError) as error:
        load_run_config(path, list(overrides))
    assert "\n" not in str(error.value)
    return error.value


def _experiment(tmp_path: Path, task: Path) -> Path:
    """An experiment running the one task file ``task``."""
    path = tmp_path / "experiment.yaml"
    path.write_text(yaml.safe_dump({"name": "probe", "tasks": [{"task": str(task)}]}))
    return path


@pytest.mark.parametrize("path", CONFIGS, ids=lambda p: str(p.relative_to(ROOT / "configs")))
def test_every_shipped_config_loads(path):
    (load_task if path.parent.name == "tasks" else load_run_config)(path)


@pytest.mark.parametrize(
    ("override", "field", "message"),
    [
        ("tasks.0.task.object.mass_kg=-1", "tasks.0.task.object.mass_kg", "must be positive, got low -1.0"),
        ("tasks.0.task.object.mass_kg=0", "tasks.0.task.object.mass_kg", "must be positive, got low 0.0"),
        ("tasks.0.task.object.top_length_m=-1", "tasks.0.task.object.top_length_m", "must be positive"),
        ("tasks.0.task.object.top_thickness_m=0", "tasks.0.task.object.top_thickness_m", "must be positive"),
        ("tasks.0.task.object.height_m=[-0.8, 0.7]", "tasks.0.task.object.height_m", "must be positive"),
        ("tasks.0.task.object.leg_width_m=[0, 0.05]", "tasks.0.task.object.leg_width_m", "must be positive"),
        ("tasks.0.task.object.leg_inset_m=-0.01", "tasks.0.task.object.leg_inset_m", "must not be negative"),
        ("tasks.0.task.object.top_thickness_m=0.8", "tasks.0.task.object.top_thickness_m", "leaves no legs"),
        ("tasks.0.task.object.leg_inset_m=0.4", "tasks.0.task.object.leg_inset_m", "meet under a top"),
        ("tasks.0.task.object.mass_kg=.inf", "tasks.0.task.object.mass_kg.low", "finite number"),
        ("tasks.0.task.object={family: chair, ranges: {density_kg_m3: [-5, -1]}}",
         "tasks.0.task.object.ranges.density_kg_m3", "must be positive, got [-5.0, -1.0]"),
        ("tasks.0.task.object={family: chair, ranges: {seat_width_m: [0, 0.5]}}",
         "tasks.0.task.object.ranges.seat_width_m", "must be positive"),
        ("tasks.0.task.object={family: chair, ranges: {seat_width_m: [0.5, 0.4]}}",
         "tasks.0.task.object.ranges.seat_width_m", "high is below low"),
        ("tasks.0.task.object={family: chair, ranges: {wheels_m: [0.1, 0.2]}}",
         "tasks.0.task.object.ranges.wheels_m", "unknown parameter of chair"),
        ("tasks.0.task.object={family: sofa}", "tasks.0.task.object.family", "unknown object family 'sofa'"),
        ("tasks.0.task.object={family: table_rect, ranges: {has_apron: [0, 2]}}",
         "tasks.0.task.object.ranges.has_apron", "lies in [0, 1]"),
        ("tasks.0.task.object={family: chair, ranges: {back_gap_m: [0.05, 0.6]}}",
         "tasks.0.task.object.ranges", "cannot be built"),
        ("tasks.0.task.motion.lift_m=-0.1", "tasks.0.task.motion.lift_m", "must not be negative"),
    ],
)
def test_sizes_and_masses_must_be_positive(override, field, message):
    error = _refused(SMOKE, override)
    assert error.field == field and error.file == str(SMOKE)
    assert message in str(error)


@pytest.mark.parametrize(
    ("value", "message"),
    [("[-3, -1]", "radius_m: must be positive, got low -3.0"), ("[3, 1]", "radius_m: high (1.0) is below low (3.0)")],
)
def test_a_range_is_ordered_and_a_radius_positive(value, message):
    error = _refused(SMOKE, f"tasks.0.task.placement.radius_m={value}")
    assert error.field == "tasks.0.task.placement.radius_m"
    assert str(error).endswith(message)  # the validator's own words, without pydantic's "Value error, "


@pytest.mark.parametrize(
    ("overrides", "field", "message"),
    [
        (["tasks.0.task.motion.translate_m=9"], "tasks.0.task.motion.translate_m", "beyond the walls"),
        (["tasks.0.task.motion.translate_m=[1, 3.5]"], "tasks.0.task.motion.translate_m", "beyond the walls"),
        (["tasks.0.task.start.position_m=[3.9, 0]"], "tasks.0.task.start.position_m", "beyond the walls"),
        (["tasks.0.task.start.position_m=[0, -2.8]", "tasks.0.task.start.tilt_deg=[20, 30]",
          "tasks.0.task.motion.translate_m=0"],
         "tasks.0.task.start.position_m", "beyond the walls"),
        (["tasks.0.task.obstacles=[{along: 0.5, lateral_m: 3.9}]"], "tasks.0.task.obstacles.0", "beyond the walls"),
        (["tasks.0.task.obstacles=[{along: 0.0}]"], "tasks.0.task.obstacles.0", "overlap the object's start"),
        (["tasks.0.task.motion.translate_m=3", "tasks.0.task.obstacles=[{along: 1.0}]"],
         "tasks.0.task.obstacles.0", "overlap the object at the goal"),
        (["tasks.0.task.motion.translate_m=3", "tasks.0.task.obstacles=[{along: 0.5}, {along: 0.55}]"],
         "tasks.0.task.obstacles.1", "overlap obstacles.0"),
    ],
)
def test_every_scene_a_task_can_draw_fits_the_room(overrides, field, message):
    error = _refused(SMOKE, *overrides)
    assert error.field == field and message in str(error)


@pytest.mark.parametrize(
    ("overrides", "field", "message"),
    [
        (["tasks.0.task.motion.translate_m=3.3"], "tasks.0.task.fixture", "beyond the walls"),
        (["tasks.0.task.motion.direction_deg=0"], "tasks.0.task.fixture", "overlap the object's start"),
        (["tasks.0.task.obstacles=[{along: 1.5}]"], "tasks.0.task.obstacles.0", "overlap the fixture table"),
        (["tasks.0.task.fixture.clearance_m=-0.1"], "tasks.0.task.fixture.clearance_m", "must not be negative"),
        (["tasks.0.task.motion.flip_deg=90"], "tasks.0.task.motion.flip_deg", "must be 0 with a fixture"),
    ],
)
def test_the_fixture_table_fits_the_room_beside_the_goal(tmp_path, overrides, field, message):
    experiment = _experiment(tmp_path, ALIGN)
    load_run_config(experiment)  # as shipped, Align's table stands in the room, clear of the chair's start
    error = _refused(experiment, *overrides)
    assert error.field == field and message in str(error)


@pytest.mark.parametrize(
    ("start", "translate", "tilt"),
    [((2.4, 0.0), 0.5, 0.0), ((2.0, 1.5), 1.0, 0.0), ((0.0, -1.8), 0.0, 25.0), ((-1.0, 2.0), 0.8, 0.0)],
)
def test_an_accepted_task_draws_only_scenes_inside_the_room(start, translate, tilt):
    """The checks err on the refusing side: a task they accept draws no object outside the room."""
    overrides = [f"tasks.0.task.start.position_m=[{start[0]}, {start[1]}]",
                 f"tasks.0.task.motion.translate_m={translate}", f"tasks.0.task.start.tilt_deg={tilt}",
                 "tasks.0.task.object.top_length_m=[1.0, 1.6]"]
    task = load_run_config(SMOKE, overrides).tasks[0].task
    for seed in range(4):
        scene = sample_scene(task, seed)
        vertices = scene.object.mesh().vertices
        for pose in (scene.T_w_init, scene.T_w_end):
            assert np.abs(vertices @ pose[:3, :3].T + pose[:3, 3])[:, :2].max() <= ROOM_HALF_M
        for box in scene.obstacles:
            assert np.all(np.abs(box.center[:2]) + box.half_size[:2] <= ROOM_HALF_M)


@pytest.mark.parametrize("family", sorted(FAMILIES))
def test_the_bounds_hold_every_draw_of_a_family(family):
    """The room checks size an object by ``largest_bounds``: no draw may reach beyond them; and
    ``smallest_bounds`` lies inside every draw."""
    lower, upper = LibraryObject(family=family).largest_bounds()
    inner_lower, inner_upper = LibraryObject(family=family).smallest_bounds()
    rng = np.random.default_rng(0)
    for _ in range(40):
        bounds = sample_family(family, rng).bounds
        assert np.all(bounds[0] >= lower - 1e-9) and np.all(bounds[1] <= upper + 1e-9)
        # the segmenter's size prior starts from the smallest object: every draw holds it
        assert np.all(bounds[0] <= inner_lower + 1e-9) and np.all(bounds[1] >= inner_upper - 1e-9)


def test_clipseg_without_a_checkpoint_is_refused():
    error = _refused(SMOKE, "stages.perception.segmenter=clipseg")
    assert error.field == "stages.perception.open_vocab_checkpoint"


def test_an_override_that_is_not_yaml_is_one_line_naming_it():
    error = _refused(SMOKE, "tasks.0.episodes=[1")
    assert error.field == "tasks.0.episodes"
    assert "override 'tasks.0.episodes=[1'" in str(error) and "not valid YAML" in str(error)


@pytest.mark.parametrize(
    ("override", "field", "message"),
    [
        ("objects.families={}", "objects.families", "the dataset has no objects"),
        ("objects.families={table_rect: {count: 0}, chair: {count: 0}}", "objects.families", "no objects"),
        ("objects.families.sofa={count: 1}", "objects.families.sofa", "unknown object family 'sofa'"),
        ("objects.families.stool.ranges={seat_height_m: [-0.5, 0.5]}", "objects.families.stool.ranges.seat_height_m",
         "must be positive"),
    ],
)
def test_a_dataset_needs_objects_of_known_families(override, field, message):
    error = _refused(SMALL_DATASET, override)
    assert error.field == field and message in str(error)


@pytest.mark.parametrize(
    ("config", "override", "field"),
    [
        (SMOKE, "tasks.0.task.object.mass_kg=-1", "tasks.0.task.object.mass_kg"),
        (SMOKE, "tasks.0.task.object.top_length_m=-1", "tasks.0.task.object.top_length_m"),
        (SMOKE, "tasks.0.task.placement.radius_m=[-3, -1]", "tasks.0.task.placement.radius_m"),
        (SMOKE, "tasks.0.task.motion.translate_m=9", "tasks.0.task.motion.translate_m"),
        (SMOKE, "tasks.0.task.object={family: sofa}", "tasks.0.task.object.family"),
        (SMOKE, "tasks.0.episodes=[1", "tasks.0.episodes"),
        (SMALL_DATASET, "objects.families={}", "objects.families"),
    ],
)
def test_the_cli_refuses_before_prefect_starts_or_anything_is_written(run_cli: CliRunner, tmp_path, config, override,
                                                                      field):
    output = tmp_path / "output"
    folder = "report_dir" if config == SMOKE else "output_dir"
    done = run_cli("run", config, "--set", override, "--set", f"{folder}={output}", check=False, timeout=300)
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("collabot: ") and f"{field}: " in lines[0], done.stderr
    assert not run_cli.state().exists() and not output.exists()
