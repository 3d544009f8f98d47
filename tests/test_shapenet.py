"""Local mesh import: ShapeNet layouts, broken meshes skipped with reasons, DA²'s normalisation."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh

from collabot.errors import ConfigError
from collabot.objects.shapenet import (
    InvalidMeshError,
    find_meshes,
    import_meshes,
    load_mesh,
    normalize_like_da2,
)


def _box(path: Path, extents=(0.4, 0.3, 0.2)) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    trimesh.creation.box(extents=extents).export(path)
    return path


def _obj(path: Path, vertices: list[str], faces: list[str]) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("".join(f"v {v}\n" for v in vertices) + "".join(f"f {f}\n" for f in faces))
    return path


def test_find_meshes_recognises_each_layout(tmp_path):
    _box(tmp_path / "core2" / "04379243" / "aaa" / "models" / "model_normalized.obj")
    _box(tmp_path / "core2" / "99999999" / "zzz" / "models" / "model_normalized.obj")
    _box(tmp_path / "core1" / "03001627" / "bbb" / "model.obj")
    _box(tmp_path / "sem" / "models-OBJ" / "models" / "ccc.obj")
    (tmp_path / "sem" / "metadata.csv").write_text(
        "fullId,category,wnsynset,wnlemmas\nwss.ccc,\"Couch,_Attributes\",n4256520,sofa\n"
    )
    for name in ("ddd.ply", "eee.stl", "fff.off", "ggg.obj"):
        _box(tmp_path / "flat" / name)
    (tmp_path / "flat" / "notes.txt").write_text("not a mesh")
    found = {source.id: source for source in find_meshes(tmp_path)}
    expected = {
        "shapenet:aaa": ("table", "core_v2"), "shapenet:zzz": ("unknown", "core_v2"),
        "shapenet:bbb": ("chair", "core_v1"), "shapenet:ccc": ("sofa", "sem"),
        "shapenet:ddd": ("unknown", "flat"), "shapenet:eee": ("unknown", "flat"),
        "shapenet:fff": ("unknown", "flat"), "shapenet:ggg": ("unknown", "flat"),
    }
    assert {key: (s.category, s.layout) for key, s in found.items()} == expected
    assert found["shapenet:bbb"].path.name == "model.obj"
    assert find_meshes(tmp_path / "core1" / "03001627")[0].category == "chair"  # a single synset folder


def test_missing_root_names_the_folder(tmp_path):
    with pytest.raises(ConfigError, match="no_such_folder"):
        find_meshes(tmp_path / "no_such_folder")
    with pytest.raises(ConfigError, match="no_such_folder"):
        import_meshes(tmp_path / "no_such_folder", np.random.default_rng(0))


TETRA_FACES = ["1 2 3", "1 2 4", "1 3 4", "2 3 4"]
BROKEN = {
    "empty.obj": ([], [], "empty"),
    "nan.obj": (["0 0 0", "1 0 0", "0 1 0", "nan 0 1"], TETRA_FACES, "non-finite"),
    "line.obj": (["0 0 0", "1 0 0", "2 0 0", "3 0 0"], TETRA_FACES, "degenerate"),
    "two.obj": (["0 0 0", "1 0 0", "0 1 0", "0 0 1"], ["1 2 3", "1 2 4"], "fewer than 4 faces"),
    "sheet.obj": (["0 0 0", "1 0 0", "1 1 0", "0 1 0", "0.5 0.5 0"], ["1 2 5", "2 3 5", "3 4 5", "4 1 5"],
                  "zero extent"),
}


@pytest.mark.parametrize("name", sorted(BROKEN))
def test_broken_mesh_raises_with_reason(tmp_path, name):
    vertices, faces, reason = BROKEN[name]
    path = _obj(tmp_path / name, vertices, faces)
    with pytest.raises(InvalidMeshError, match=reason) as caught:
        load_mesh(path)
    assert caught.value.path == path and reason in caught.value.reason


def test_unparseable_file_is_a_load_failure(tmp_path):
    path = tmp_path / "junk.ply"
    path.write_text("certainly not a ply file")
    with pytest.raises(InvalidMeshError, match="load failed"):
        load_mesh(path)


def test_import_skips_broken_meshes_and_keeps_the_rest(tmp_path):
    _box(tmp_path / "good1.obj", (2.5, 1.0, 0.8))
    _box(tmp_path / "good2.stl", (0.5, 0.4, 0.3))
    for name, (vertices, faces, _) in BROKEN.items():
        _obj(tmp_path / name, vertices, faces)
    report = import_meshes(tmp_path, np.random.default_rng(3))
    assert [obj.id for obj in report.objects] == ["shapenet:good1", "shapenet:good2"]
    reasons = {path.name: reason for path, reason in report.skipped}
    assert set(reasons) == set(BROKEN)
    for name, (_, _, reason) in BROKEN.items():
        assert reason in reasons[name]
    again = import_meshes(tmp_path, np.random.default_rng(3))
    assert [o.scale for o in again.objects] == [o.scale for o in report.objects]  # same seed → same scales
    assert len(import_meshes(tmp_path, np.random.default_rng(3), limit=1).objects) == 1


def test_duplicate_ids_keep_the_first_copy(tmp_path):
    _box(tmp_path / "04379243" / "same" / "model.obj")
    _box(tmp_path / "03001627" / "same" / "model.obj")
    report = import_meshes(tmp_path, np.random.default_rng(0))
    assert len(report.objects) == 1 and report.objects[0].category == "chair"  # path order: 03001627 first
    assert "duplicate id shapenet:same" in report.skipped[0][1]


def _lopsided_mesh() -> trimesh.Trimesh:
    """A cone on a box: its area-weighted centroid is neither the bounding-box centre nor the vertex mean."""
    cone = trimesh.creation.cone(radius=0.3, height=1.4)
    box = trimesh.creation.box(extents=(2.0, 0.5, 0.4))
    mesh = trimesh.util.concatenate([box, cone])
    mesh.apply_translation([3.0, -1.0, 0.5])
    return mesh


def test_normalisation_centres_area_weighted_centroid_and_scales_large_meshes():
    mesh = _lopsided_mesh()
    original = mesh.vertices.copy()
    assert not np.allclose(mesh.centroid, mesh.bounds.mean(axis=0))
    largest = float(mesh.extents.max())
    assert largest > 1.0
    normalised, scale = normalize_like_da2(mesh, np.random.default_rng(0))
    assert 0.6 / largest <= scale <= 1.0 / largest
    assert 0.6 - 1e-9 <= normalised.extents.max() <= 1.0 + 1e-9
    np.testing.assert_allclose(normalised.centroid, 0.0, atol=1e-12)
    np.testing.assert_allclose(normalised.vertices, (mesh.vertices - mesh.centroid) * scale, atol=1e-12)
    np.testing.assert_array_equal(mesh.vertices, original)  # the input is left as it was
    assert normalize_like_da2(mesh, np.random.default_rng(0))[1] == scale  # same rng state → same scale
    draws = {normalize_like_da2(mesh, np.random.default_rng(seed))[1] for seed in range(20)}
    assert len(draws) == 20 and all(0.6 / largest <= s <= 1.0 / largest for s in draws)


def test_small_meshes_keep_their_size_and_explicit_scale_is_used():
    mesh = trimesh.creation.box(extents=(0.9, 0.5, 0.2))
    mesh.apply_translation([0.1, 0.2, 0.3])
    normalised, scale = normalize_like_da2(mesh, np.random.default_rng(0))
    assert scale == 1.0
    np.testing.assert_allclose(normalised.extents, [0.9, 0.5, 0.2])
    np.testing.assert_allclose(normalised.centroid, 0.0, atol=1e-12)
    fixed, used = normalize_like_da2(_lopsided_mesh(), scale=0.25)
    assert used == 0.25
    np.testing.assert_allclose(fixed.extents, _lopsided_mesh().extents * 0.25)
    with pytest.raises(ConfigError, match="exactly one"):
        normalize_like_da2(mesh)
    with pytest.raises(ConfigError, match="exactly one"):
        normalize_like_da2(mesh, np.random.default_rng(0), scale=1.0)
    with pytest.raises(ConfigError, match="positive"):
        normalize_like_da2(mesh, scale=-1.0)
