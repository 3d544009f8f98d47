"""Our DA² files as DA²'s own tools read them: contacts on the mesh DA²'s loader builds, DA²'s scores.

``_load_like_da2`` follows DA²'s reader conventions (``load_mesh`` and ``load_dual_grasps`` in
``DA2_tools/utils.py`` of github.com/ymxlzgy/DA2): trimesh loads ``object/file`` under the mesh
root, the mesh is translated by minus trimesh's area-weighted ``centroid`` and then scaled by
``object/scale``; the grasp keys are used as stored. The files are made as the dataset pipeline
makes them (``tasks/dataset.py``): procedural objects with their origin on the floor, and an
imported mesh already centred and scaled by ``normalize_like_da2``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np
import open3d as o3d
import pytest
import trimesh
from scipy.stats import spearmanr

from collabot.data.annotate import annotate_grasps
from collabot.data.da2 import da2_filename, da2_qualities, read_da2, write_da2
from collabot.data.dataset_object import load_mesh_file, mesh_bytes
from collabot.grasping.options import AnnotationOptions
from collabot.objects.families import sample_family
from collabot.objects.shapenet import normalize_like_da2

OPTIONS = AnnotationOptions(surface_samples=1500, max_grasps=60, pairs=16)
FAMILIES = ("table_rect", "chair", "shelf", "stool")
DA2_FIELDS = ("Force_closure", "Dexterity", "Torque_optimization")
MARKER_JAW_CENTER = np.array([0.0, 0.0675, 0.0, 1.0])
"""Where DA²'s Robotiq marker (``create_robotiq_marker``) has the middle of its jaws, in its own frame."""


@dataclass(frozen=True)
class Da2View:
    """A grasp file as DA²'s tools see it, and our ω of the same pairs for comparison."""

    mesh: trimesh.Trimesh
    transforms: np.ndarray
    grasp_points: np.ndarray
    center: np.ndarray
    end_points: np.ndarray
    qualities: dict[str, np.ndarray]
    omega: np.ndarray


def _load_like_da2(path: Path, mesh_root: Path) -> Da2View:
    with h5py.File(path, "r") as h5:
        mesh_file, scale = h5["object/file"][()].decode("utf-8"), h5["object/scale"][()]
        keys = {name: h5[f"grasps/{name}"][()] for name in ("transforms", "grasp_points", "center", "end_points")}
        qualities = {name: h5[f"grasps/qualities/{name}"][()].reshape(-1) for name in DA2_FIELDS}
        omega = h5["collabot/qualities/force_closure"][()]
    mesh = trimesh.load(os.path.join(mesh_root, mesh_file))
    mesh.apply_translation(-mesh.centroid)
    mesh.apply_scale(scale)
    return Da2View(mesh, qualities=qualities, omega=omega, **keys)


def _surface_distance(mesh: trimesh.Trimesh, points: np.ndarray) -> np.ndarray:
    """Unsigned distance to the triangles (open3d: trimesh's closest_point needs rtree, not installed)."""
    scene = o3d.t.geometry.RaycastingScene()
    vertices, faces = mesh.vertices.astype(np.float32), mesh.faces.astype(np.uint32)
    scene.add_triangles(o3d.core.Tensor(vertices), o3d.core.Tensor(faces))
    return scene.compute_distance(o3d.core.Tensor(points.reshape(-1, 3).astype(np.float32))).numpy()


def _write_like_the_pipeline(root: Path, stem: str, mesh: trimesh.Trimesh, scale: float, rng: np.random.Generator,
                             center_of_mass: np.ndarray | None = None, mass: float | None = None) -> Path:
    """Mesh file under ``meshes/`` and its grasp file under ``grasps/``, as ``tasks/dataset.py`` writes them."""
    mesh_path = root / "meshes" / f"{stem}.ply"
    mesh_path.parent.mkdir(parents=True, exist_ok=True)
    mesh_path.write_bytes(mesh_bytes(mesh))
    stored = load_mesh_file(mesh_path)
    grasps = annotate_grasps(stored, OPTIONS, rng, center_of_mass, mass)
    return write_da2(root / "grasps" / da2_filename(stem, scale), grasps, f"meshes/{stem}.ply", scale,
                     mesh_centroid=stored.centroid)


@pytest.fixture(scope="module")
def dataset(tmp_path_factory) -> tuple[Path, list[Path]]:
    """A dataset folder (DA²'s ``--mesh_root``) with four procedural objects and one imported board."""
    root = tmp_path_factory.mktemp("da2")
    files = []
    for k, family in enumerate(FAMILIES):
        model = sample_family(family, np.random.default_rng(k))
        files.append(_write_like_the_pipeline(root, family, model.mesh(), 1.0, np.random.default_rng(k),
                                              model.center_of_mass, model.mass))
    board = trimesh.creation.box(extents=[1.4, 0.7, 0.04])
    board.apply_translation([0.3, -0.2, 0.5])  # off the origin, larger than 1: DA²'s rule rescales it
    normalised, scale = normalize_like_da2(board, np.random.default_rng(5))
    assert scale < 1.0
    files.append(_write_like_the_pipeline(root, "board", normalised, scale, np.random.default_rng(5)))
    return root, files


def test_contacts_lie_on_the_mesh_da2s_loader_builds(dataset):
    root, files = dataset
    for path in files:
        view = _load_like_da2(path, root)
        assert len(view.grasp_points) > 0, path.name
        distance = _surface_distance(view.mesh, view.grasp_points)
        assert distance.max() < 1e-3, f"{path.name}: contact {distance.max():.3f} m off the surface"
        # the marker's jaws are centred on the contacts and close along its x axis
        points = view.grasp_points.reshape(-1, 2, 2, 3)
        midpoint = points.mean(axis=2)
        np.testing.assert_allclose((view.transforms @ MARKER_JAW_CENTER)[..., :3], midpoint, atol=1e-9)
        np.testing.assert_allclose(view.center, midpoint, atol=1e-9)
        np.testing.assert_allclose(view.end_points.mean(axis=2), midpoint, atol=1e-9)
        across = np.cross(points[:, :, 0] - midpoint, view.transforms[..., :3, 0])
        assert np.abs(across).max() < 1e-9, path.name


def test_our_reader_keeps_our_frame_beside_da2s(dataset):
    root, files = dataset
    for path in files:
        file, view = read_da2(path), _load_like_da2(path, root)
        mesh = load_mesh_file(root / file.object_file)
        np.testing.assert_allclose(file.da2_origin, mesh.centroid, atol=1e-12)
        assert _surface_distance(mesh, file.grasps.contacts).max() < 1e-3, path.name
        ours = file.grasps.contacts[file.grasps.pairs].reshape(-1, 4, 3)
        np.testing.assert_allclose(ours - file.da2_origin, view.grasp_points, atol=1e-12)


def test_force_closure_is_da2s_higher_is_better_score(dataset):
    root, files = dataset
    for path in files:
        view = _load_like_da2(path, root)
        score = view.qualities["Force_closure"]
        assert np.all((score >= 0.0) & (score <= 1.0)), path.name
        assert np.mean(score >= 0.5) >= 0.5, f"{path.name}: DA²'s >= 0.5 filter keeps {np.mean(score >= 0.5):.0%}"
        # both measure the net wrench of unit normal forces: a lower ω (better) is a higher score
        assert spearmanr(view.omega, score)[0] < -0.8, path.name


def test_dexterity_and_torque_lie_in_da2s_ranges(dataset):
    root, files = dataset
    for path in files:
        view = _load_like_da2(path, root)
        dexterity, torque = view.qualities["Dexterity"], view.qualities["Torque_optimization"]
        assert np.all((dexterity > 0.0) & (dexterity <= 1.0)), path.name
        assert np.mean(dexterity >= 0.5) >= 0.5, path.name
        assert np.all((torque >= 0.5) & (torque <= 1.0)), path.name


def _dual_grasp(center_0: list[float], center_1: list[float], closing: list[float],
                half_width: float = 0.02) -> tuple[np.ndarray, np.ndarray]:
    """(4, 3) contacts and inward normals of two exactly antipodal grasps closing along ``closing``."""
    axis = np.asarray(closing, dtype=float) / np.linalg.norm(closing)
    points = [c + s * half_width * axis for c in (np.asarray(center_0), np.asarray(center_1)) for s in (1, -1)]
    return np.array(points), np.array([-axis, axis, -axis, axis])


def _scores(points: np.ndarray, normals: np.ndarray) -> dict[str, float]:
    return {name: float(value[0]) for name, value in da2_qualities(points[None], normals[None]).items()}


def test_a_clearly_better_pair_scores_higher():
    points, normals = _dual_grasp([0.4, 0.0, 0.3], [0.4, 0.0, -0.3], closing=[0, 1, 0])  # one above the other
    best = _scores(points, normals)
    assert best["Force_closure"] == pytest.approx(1.0)  # the normal forces cancel exactly
    tilted = normals.copy()
    tilted[2:] = [[0.0, -np.cos(0.2), np.sin(0.2)], [0.0, np.cos(0.2), np.sin(0.2)]]  # grasp 1 off by 0.2 rad
    assert 0.0 < _scores(points, tilted)["Force_closure"] < best["Force_closure"]
    assert _scores(points, np.tile([0.0, 0.0, 1.0], (4, 1)))["Force_closure"] == 0.0  # every finger pushes up

    # the same pair twice as far from the centroid: longer lever arms, lower dexterity
    assert _scores(2 * points, normals)["Dexterity"] < best["Dexterity"] <= 1.0

    # one grasp above the other: the cheapest wrench is a vertical lift; side by side it is horizontal
    assert best["Torque_optimization"] == pytest.approx(1.0, abs=1e-6)
    side = _scores(*_dual_grasp([0.4, 0.3, 0.0], [0.4, -0.3, 0.0], closing=[0, 0, 1]))
    assert side["Torque_optimization"] == pytest.approx(0.5, abs=1e-6)
