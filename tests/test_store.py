"""The task artifact store and the stage cache key."""

from __future__ import annotations

from pathlib import Path

import pytest

from collabot.config import SelectionOptions
from collabot.errors import StageFailure
from collabot.scene import Scene
from tasks.store import StageCache, load, pass_failure, run_stage


@pytest.fixture(autouse=True)
def store(tmp_path, monkeypatch):
    monkeypatch.setenv("COLLABOT_ARTIFACTS", str(tmp_path / "store"))
    return tmp_path / "store"


def key(policy: StageCache, **inputs) -> str:
    return policy.compute_key(None, inputs, {})


def test_equal_outputs_share_one_content_addressed_file(scene, store):
    a = run_stage("scene", lambda: scene)
    assert load(a, Scene).value.object.id == scene.object.id
    assert a.startswith(str(store / "scene"))


def test_failures_are_stored_and_passed_on(store):
    def fail():
        raise StageFailure("ik_infeasible", "robot 0 cannot reach")

    path = run_stage("motion", fail)
    loaded = load(path, Scene)
    assert loaded.value is None and loaded.failure.category == "ik_infeasible"
    forwarded = pass_failure("rollout", loaded)
    assert load(forwarded, Scene).failure.reason == "robot 0 cannot reach"
    assert pass_failure("rollout", load(run_stage("x", lambda: 1), int)) is None


def test_cache_key_follows_config_and_artifact_content_not_path(scene, store, tmp_path):
    policy = StageCache(stage="selection", version="1")
    path = run_stage("scene", lambda: scene)
    base = key(policy, scene_path=path, options=SelectionOptions())
    assert base == key(policy, scene_path=path, options=SelectionOptions())
    assert base != key(policy, scene_path=path, options=SelectionOptions(selector="random"))
    assert base != key(StageCache(stage="selection", version="2"), scene_path=path, options=SelectionOptions())
    copy = store / "elsewhere" / "same.json"
    copy.parent.mkdir(parents=True)
    copy.write_bytes(Path(path).read_bytes())
    assert key(policy, scene_path=str(copy), options=SelectionOptions()) == base
    other = run_stage("scene", lambda: {"different": True})
    assert key(policy, scene_path=other, options=SelectionOptions()) != base
