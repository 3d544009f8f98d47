"""The packaged LoGNet: it loads weights-only, says what made it, and gives an episode its K candidates."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch

from collabot.artifacts import file_digest
from collabot.errors import ArtifactError
from collabot.grasping.options import AnnotationOptions, GraspOptions
from collabot.grasping.validity import GraspValidator
from collabot.lognet import shipped
from collabot.lognet.runtime import CHECKPOINT_FORMAT, load_checkpoint
from collabot.pipeline import steps


def test_the_packaged_checkpoint_is_small_plain_and_described():
    path = shipped.shipped_checkpoint()
    assert path.stat().st_size <= shipped.MAX_BYTES
    payload = torch.load(path, weights_only=True)  # no pickled code
    assert payload["format"] == CHECKPOINT_FORMAT
    provenance = json.loads((path.parent / shipped.PROVENANCE_NAME).read_text())
    assert provenance["checkpoint_sha256"] == file_digest(path)
    assert {"code_version", "dataset", "training", "evaluation"} <= set(provenance)
    assert provenance["training"]["model"]["hypotheses"] == load_checkpoint(path)[0].config.hypotheses


def test_a_missing_packaged_checkpoint_is_named(monkeypatch, tmp_path):
    monkeypatch.setattr(shipped, "WEIGHTS", tmp_path)
    with pytest.raises(ArtifactError, match=r"lognet\.pt"):
        shipped.episode_checkpoint(GraspOptions(source="lognet"))


@pytest.mark.slow
def test_lognet_candidates_from_the_robots_cameras_with_the_packaged_checkpoint(task_config, stages):
    """TABLE-2 seen by its robots' cameras: K candidates from the packaged model, most physically valid."""
    from collabot.scene import sample_scene

    scene = sample_scene(task_config, seed=3)
    perception = steps.perceive(scene, task_config.object, task_config.start, task_config.robot,
                                stages.perception.model_copy(update={"source": "cameras"}), stages.sim)
    options = GraspOptions(source="lognet")
    candidates = steps.propose_candidates(scene, perception.cloud, options, task_config.num_candidates,
                                          perception.cameras)
    assert len(candidates) == task_config.num_candidates
    checks = GraspValidator(scene.object.mesh(), AnnotationOptions(), np.random.default_rng(0))
    outcome = checks.check(np.array([c.grasp.T_o_g for c in candidates])).outcome
    assert np.mean(outcome == "valid") >= 0.7, outcome


def test_a_named_checkpoint_that_is_not_there_is_a_config_error(tmp_path):
    from collabot.config import load_experiment
    from collabot.errors import ConfigError

    with pytest.raises(ConfigError, match=r"stages\.grasping\.checkpoint: .*nope\.pt: no LoGNet checkpoint there"):
        load_experiment(Path("configs/experiments/smoke.yaml"),
                        ["stages.grasping.source=lognet", f"stages.grasping.checkpoint={tmp_path / 'nope.pt'}"])
    assert GraspOptions(source="analytic", checkpoint=str(tmp_path / "nope.pt")).source == "analytic"  # unused: fine
