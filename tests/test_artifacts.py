"""Atomic writes and the dataclass JSON codec."""

from __future__ import annotations

import json

import numpy as np
import pytest

from collabot.artifacts import atomic_write_text, from_jsonable, read_json, to_jsonable
from collabot.errors import ArtifactError
from collabot.scene import Scene


def test_scene_round_trips_through_json(tmp_path, scene):
    path = atomic_write_text(tmp_path / "scene.json", json.dumps(to_jsonable(scene)))
    back = read_json(path, Scene)
    assert back.object.id == scene.object.id
    np.testing.assert_array_equal(back.base_poses, scene.base_poses)
    np.testing.assert_array_equal(back.object.parts[1].half_size, scene.object.parts[1].half_size)
    assert back.object.inertia == pytest.approx(scene.object.inertia)
    assert from_jsonable(Scene, to_jsonable(scene)).T_w_end.tolist() == scene.T_w_end.tolist()


def test_failed_write_leaves_the_old_file_and_no_temporary(tmp_path):
    path = atomic_write_text(tmp_path / "a.txt", "old")

    class Boom(str):
        def encode(self, *args, **kwargs):
            raise RuntimeError("disk full")

    with pytest.raises(RuntimeError):
        atomic_write_text(path, Boom("new"))
    assert path.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["a.txt"]


def test_missing_and_corrupt_artifacts_are_named(tmp_path):
    with pytest.raises(ArtifactError, match="not found"):
        read_json(tmp_path / "none.json")
    (tmp_path / "bad.json").write_text("{")
    with pytest.raises(ArtifactError, match=r"bad\.json: not valid JSON"):
        read_json(tmp_path / "bad.json")
