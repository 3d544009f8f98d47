"""Cameras, back-projection, segmentation and fusion."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from collabot.errors import ConfigError
from collabot.objects.options import LibraryObject, TableFamily
from collabot.perception.camera import CameraIntrinsics, CameraView, SceneRenderer, back_project, look_at, project
from collabot.perception.fuse import cloud_quality, fuse_views
from collabot.perception.open_vocab import clipseg_segmenter
from collabot.perception.segment import geometric_segment, mask_iou, oracle_segmenter
from collabot.perception.size_prior import size_prior
from collabot.scene.options import StartPose

K = CameraIntrinsics.from_fovy(160, 120, 45.0)
# the priors of the episode table's and the chair family's default ranges, upright
PRIOR = {"table": size_prior(TableFamily(), StartPose()),
         "chair": size_prior(LibraryObject(family="chair"), StartPose())}


def test_project_then_back_project_returns_the_point():
    T = look_at(np.array([2.0, -1.0, 1.5]), np.array([0.0, 0.0, 0.4]))
    point = np.array([[0.3, 0.2, 0.5]])
    uv, z = project(point, T, K)
    depth = np.zeros((K.height, K.width), dtype=float)
    u, v = uv[0]
    # put the point's depth at its (fractional) pixel by shifting the principal point
    shifted = CameraIntrinsics(K.width, K.height, K.fx, K.fy, K.cx + round(u) - u, K.cy + round(v) - v)
    depth[round(v), round(u)] = z[0]
    mask = depth > 0
    np.testing.assert_allclose(back_project(depth, mask, T, shifted), point, atol=1e-9)


def _plane_view(view_id: int, position: np.ndarray, height: float) -> CameraView:
    """Analytic depth of the horizontal plane z = height seen from ``position``."""
    T = look_at(position, np.array([0.0, 0.0, height]))
    v, u = np.mgrid[0:K.height, 0:K.width]
    rays = np.stack([(u - K.cx) / K.fx, (v - K.cy) / K.fy, np.ones_like(u, dtype=float)], axis=-1) @ T[:3, :3].T
    t = (height - position[2]) / rays[..., 2]
    depth = np.where(t > 0, t, 0.0)  # z-depth equals t because the ray's camera-frame z is 1
    return CameraView(view_id, np.zeros((K.height, K.width, 3), np.uint8), depth.astype(np.float32),
                      np.zeros((K.height, K.width), int), T, K, 0.0)


def test_fusion_of_two_views_keeps_view_ids_and_faces_normals_to_the_cameras():
    views = [_plane_view(0, np.array([1.5, 0.0, 1.5]), 0.5), _plane_view(1, np.array([-1.5, 0.5, 1.5]), 0.5)]
    masks = [np.hypot(*np.mgrid[0:K.height, 0:K.width] - np.array([[[60]], [[80]]])) < 30 for _ in views]
    cloud = fuse_views(views, masks)
    assert set(np.unique(cloud.view_ids)) == {0.0, 1.0}
    np.testing.assert_allclose(cloud.points[:, 2], 0.5, atol=1e-3)
    assert np.all(cloud.normals[:, 2] > 0.95), cloud.normals[:, 2].min()
    surface = np.column_stack([np.random.default_rng(0).uniform(-0.2, 0.2, (500, 2)), np.full(500, 0.5)])
    assert cloud_quality(cloud, surface)["accuracy_m"] < 0.3


SCENE_XML = """
<mujoco><worldbody>
  <light pos="0 0 4" dir="0 0 -1" directional="true"/>
  <geom name="floor" type="plane" size="4 4 0.1"/>
  <body name="table" pos="0 0 0">
    <geom name="top" type="box" pos="0 0 0.735" size="0.6 0.4 0.015"/>
    <geom name="leg0" type="box" pos="0.5 0.3 0.36" size="0.02 0.02 0.36"/>
    <geom name="leg1" type="box" pos="-0.5 0.3 0.36" size="0.02 0.02 0.36"/>
    <geom name="leg2" type="box" pos="0.5 -0.3 0.36" size="0.02 0.02 0.36"/>
    <geom name="leg3" type="box" pos="-0.5 -0.3 0.36" size="0.02 0.02 0.36"/>
  </body>
  <body name="crate" pos="1.4 0.9 0.2"><geom name="crate" type="box" size="0.2 0.2 0.2"/></body>
</worldbody></mujoco>
"""


@pytest.fixture(scope="module")
def rendered():
    model = mujoco.MjModel.from_xml_string(SCENE_XML)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    renderer = SceneRenderer(model, 320, 240)
    view = renderer.capture(data, look_at(np.array([2.8, -1.5, 1.6]), np.array([0.2, 0.2, 0.4])), 0)
    renderer.close()
    table = {g for g in range(model.ngeom) if model.body(model.geom_bodyid[g]).name == "table"}
    return view, table


def test_rendered_depth_back_projects_onto_the_floor(rendered):
    view, _ = rendered
    floor = view.geom_ids == 0
    points = back_project(view.depth, floor, view.T_w_c, view.intrinsics)
    assert len(points) > 1000 and np.abs(points[:, 2]).max() < 1e-4


def test_geometric_segmenter_picks_the_table_not_the_crate(rendered):
    view, table_geoms = rendered
    truth = oracle_segmenter(table_geoms)(view, "table")
    mask = geometric_segment(view, PRIOR["table"])
    assert mask_iou(mask, truth) > 0.9
    crate = view.geom_ids == max(g for g in range(8))
    assert not np.any(mask & crate)


def test_missing_open_vocabulary_checkpoint_is_a_clear_error(tmp_path):
    missing = tmp_path / "clipseg"
    with pytest.raises(ConfigError, match="CLIPSeg checkpoint folder not found") as error:
        clipseg_segmenter(str(missing))
    assert error.value.field == "stages.perception.open_vocab_checkpoint" and str(missing) in str(error.value)


CHAIR_AND_TABLE_XML = """
<mujoco><worldbody>
  <light pos="0 0 3" dir="0 0 -1" directional="true"/>
  <geom name="floor" type="plane" size="4 4 0.1"/>
  <body name="table" pos="0 0 0">
    <geom type="box" pos="0 0 0.735" size="0.6 0.4 0.015"/>
    <geom type="box" pos="0.5 0.3 0.36" size="0.02 0.02 0.36"/>
    <geom type="box" pos="-0.5 0.3 0.36" size="0.02 0.02 0.36"/>
    <geom type="box" pos="0.5 -0.3 0.36" size="0.02 0.02 0.36"/>
    <geom type="box" pos="-0.5 -0.3 0.36" size="0.02 0.02 0.36"/>
  </body>
  <body name="chair" pos="1.3 -0.2 0">
    <geom type="box" pos="0 0 0.44" size="0.22 0.22 0.015"/>
    <geom type="box" pos="0.2 0.2 0.215" size="0.018 0.018 0.215"/>
    <geom type="box" pos="-0.2 0.2 0.215" size="0.018 0.018 0.215"/>
    <geom type="box" pos="0.2 -0.2 0.45" size="0.018 0.018 0.45"/>
    <geom type="box" pos="-0.2 -0.2 0.45" size="0.018 0.018 0.45"/>
    <geom type="box" pos="0 -0.2 0.75" size="0.18 0.01 0.14"/>
  </body>
</worldbody></mujoco>
"""


@pytest.mark.parametrize("category", ["table", "chair"])
def test_geometric_segmenter_picks_the_named_object_among_two(category):
    model = mujoco.MjModel.from_xml_string(CHAIR_AND_TABLE_XML)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    renderer = SceneRenderer(model, 320, 240)
    target = np.array([0.0, 0.0, 0.4]) if category == "table" else np.array([1.3, -0.2, 0.4])
    view = renderer.capture(data, look_at(np.array([1.2, -3.0, 1.6]), target), 0)
    renderer.close()
    geoms = {g for g in range(model.ngeom) if model.body(model.geom_bodyid[g]).name == category}
    other = {g for g in range(model.ngeom) if model.body(model.geom_bodyid[g]).name not in (category, "world")}
    mask = geometric_segment(view, PRIOR[category])
    assert mask_iou(mask, oracle_segmenter(geoms)(view, category)) > 0.9
    assert not np.any(mask & np.isin(view.geom_ids, sorted(other)))
