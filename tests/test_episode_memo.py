"""The episode memo: one record per finished episode, trusted only while its artifacts are intact."""

from __future__ import annotations

import shutil
from collections import Counter
from pathlib import Path

from collabot.pipeline import episode_parameters
from collabot.pipeline.options import StageOptions
from collabot.scene.options import TaskConfig
from collabot.store import ArtifactStore
from tasks.episode_memo import MEMO_FOLDER, episode_key, read_memo, write_memo


def parameters(**stages) -> dict:
    task = TaskConfig(name="memo", instruction="Lift the table.")
    return episode_parameters(task, StageOptions(**stages), seed=7, object_seed=None, episode=0)


def stored_episode(store: ArtifactStore) -> dict[str, str]:
    return {stage: store.run(stage, lambda stage=stage: {"stage": stage}) for stage in ("scene", "result")}


def test_the_key_is_stable_and_changes_with_anything_a_stage_reads():
    key = episode_key(parameters())
    assert key == episode_key(parameters())
    assert key != episode_key({**parameters(), "seed": 8})
    assert key != episode_key(parameters(success={"slip_limit_m": 0.05}))
    assert key != episode_key({**parameters(), "folder": "elsewhere"})


def test_a_memo_is_read_back_and_survives_moving_the_store(tmp_path: Path):
    store = ArtifactStore(tmp_path / "a")
    paths = stored_episode(store)
    key = episode_key(parameters())
    assert read_memo(store, key) is None
    write_memo(store, key, paths, Counter({"Completed": 2}))
    assert read_memo(store, key) == paths
    shutil.copytree(store.root, tmp_path / "b")
    moved = ArtifactStore(tmp_path / "b")
    assert read_memo(moved, key) == {stage: str(moved.root / Path(p).relative_to(store.root))
                                      for stage, p in paths.items()}


def test_a_memo_naming_a_damaged_or_missing_artifact_is_not_trusted(tmp_path: Path):
    store = ArtifactStore(tmp_path)
    paths = stored_episode(store)
    key = episode_key(parameters())
    write_memo(store, key, paths, Counter({"Cached": 2}))
    Path(paths["result"]).write_text('{"value": {"stage": "tampered"}, "seconds": 0.0}')
    assert read_memo(store, key) is None
    Path(paths["result"]).unlink()
    assert read_memo(store, key) is None
    (store.root / MEMO_FOLDER / f"{key}.json").write_text("{not json")
    assert read_memo(store, key) is None


def test_an_episode_with_a_stage_failed_for_this_run_only_is_not_memoised(tmp_path: Path):
    store = ArtifactStore(tmp_path)
    key = episode_key(parameters())
    write_memo(store, key, stored_episode(store), Counter({"Cached": 1, "Failed": 1}))
    assert read_memo(store, key) is None
