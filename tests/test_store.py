"""The artifact store (a value handed to every task) and the stage cache key."""

from __future__ import annotations

from pathlib import Path

import pytest

from collabot.errors import ArtifactError, StageFailure
from collabot.grasping.options import SelectionOptions
from collabot.scene import Scene
from collabot.store import ArtifactStore, load
from tasks.cache import StageCache


@pytest.fixture
def store(tmp_path) -> ArtifactStore:
    return ArtifactStore(tmp_path / "store")


def key(policy: StageCache, **inputs) -> str:
    return policy.compute_key(None, inputs, {})


def test_equal_outputs_share_one_content_addressed_file(scene, store):
    a = store.run("scene", lambda: scene)
    assert load(a, Scene).value.object.id == scene.object.id
    assert a.startswith(str(store.root / "scene"))


def test_the_store_is_where_it_was_built_whatever_the_environment_says(scene, tmp_path, monkeypatch):
    monkeypatch.setenv("COLLABOT_ARTIFACTS", str(tmp_path / "elsewhere"))
    monkeypatch.chdir(tmp_path)
    store = ArtifactStore(Path("relative"))
    path = store.run("scene", lambda: scene)
    assert Path(path).is_relative_to(tmp_path / "relative") and store.holds(path)
    assert not store.holds(str(tmp_path / "outside.json"))
    assert not (tmp_path / "elsewhere").exists()


def test_failures_are_stored_and_passed_on(store):
    def fail():
        raise StageFailure("ik_infeasible", "robot 0 cannot reach", attempts=4)

    path = store.run("motion", fail)
    loaded = load(path, Scene)
    assert loaded.value is None and loaded.failure.category == "ik_infeasible"
    forwarded = store.pass_failure("rollout", loaded)
    assert load(forwarded, Scene).failure.reason == "robot 0 cannot reach"
    assert load(forwarded, Scene).failure.attempts == 4  # the grasp sets tried, for the result row
    assert store.pass_failure("rollout", load(store.run("x", lambda: 1), int)) is None


def test_cache_key_follows_config_and_artifact_content_not_path(scene, store):
    policy = StageCache(stage="selection", version="1")
    path = store.run("scene", lambda: scene)
    base = key(policy, store=store, scene_path=path, options=SelectionOptions())
    assert base == key(policy, store=store, scene_path=path, options=SelectionOptions())
    assert base != key(policy, store=store, scene_path=path, options=SelectionOptions(selector="random"))
    assert base != key(StageCache(stage="selection", version="2"), store=store, scene_path=path,
                       options=SelectionOptions())
    copy = store.root / "elsewhere" / "same.json"
    copy.parent.mkdir(parents=True)
    copy.write_bytes(Path(path).read_bytes())
    assert key(policy, store=store, scene_path=str(copy), options=SelectionOptions()) == base
    other = store.run("scene", lambda: {"different": True})
    assert key(policy, store=store, scene_path=other, options=SelectionOptions()) != base
    # artifact paths inside a dict of inputs (a stage table's inputs) are keyed by content too
    assert key(policy, store=store, inputs={"scene": path}) == key(policy, store=store, inputs={"scene": str(copy)})


def test_the_store_location_is_not_part_of_the_key(scene, tmp_path):
    policy = StageCache(stage="scene", version="1")
    a, b = ArtifactStore(tmp_path / "a"), ArtifactStore(tmp_path / "b")
    path_a = a.run("scene", lambda: scene)
    path_b = b.root / Path(path_a).relative_to(a.root)
    path_b.parent.mkdir(parents=True)
    path_b.write_bytes(Path(path_a).read_bytes())
    assert key(policy, store=a, scene_path=path_a) == key(policy, store=b, scene_path=str(path_b))


def test_an_edited_or_truncated_artifact_is_refused_and_a_rewrite_heals_it(store):
    failure = StageFailure("ik_infeasible", "robot 0 cannot reach")
    path = Path(store.store_failure("motion", failure))  # a record with no wall time: the same bytes each time
    original = path.read_bytes()
    path.write_text('{"value": {"success": true}, "seconds": 0.0}')  # valid JSON, not what was written
    with pytest.raises(ArtifactError, match=f"{path}: content does not match its digest"):
        load(path, dict)
    assert not store.intact(path)
    path.write_bytes(original[:10])
    with pytest.raises(ArtifactError, match="does not match"):
        load(path, dict)
    path.unlink()
    with pytest.raises(ArtifactError, match="artifact not found"):
        load(path, dict)
    # storing the same record again writes it whole, at the same name
    assert store.store_failure("motion", failure) == str(path)
    assert path.read_bytes() == original and load(path, dict).failure.reason == failure.reason
