"""Pinhole cameras on the robots and RGB-D + instance rendering of the simulated scene.

Frames: a camera pose ``T_w_c`` uses the OpenCV convention (x right, y down, z forward).
Each robot carries a pan-tilt camera on its mast; at capture it looks at the task's p_init
(the paper assumes known camera poses and a known initial object pose region).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import mujoco
import numpy as np

MAST_HEIGHT = 1.6  # [m] default camera height on a robot's mast
LOOK_AT_HEIGHT = 0.4  # [m] above p_init the cameras aim at: the middle of a table-sized object


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics [px] of a ``width`` × ``height`` image."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    @classmethod
    def from_fovy(cls, width: int, height: int, fovy_deg: float) -> CameraIntrinsics:
        """MuJoCo's convention: vertical field of view, square pixels, centre at the image middle."""
        f = 0.5 * height / np.tan(np.deg2rad(fovy_deg) / 2)
        return cls(width, height, f, f, (width - 1) / 2, (height - 1) / 2)


@dataclass(frozen=True)
class CameraView:
    """One RGB-D capture.

    Attributes:
        view_id: index of the view (robot index for robot cameras).
        rgb: (H, W, 3) uint8.
        depth: (H, W) z-depth [m] along the optical axis; 0 where nothing was hit.
        geom_ids: (H, W) MuJoCo geom id per pixel, -1 for background (simulator ground truth,
            used only by the oracle segmenter and for quality figures).
        T_w_c: (4, 4) camera pose in the world (OpenCV axes).
        intrinsics: pinhole intrinsics.
        render_s: wall time [s] of rendering this view.
    """

    view_id: int
    rgb: np.ndarray
    depth: np.ndarray
    geom_ids: np.ndarray
    T_w_c: np.ndarray
    intrinsics: CameraIntrinsics
    render_s: float


def look_at(position: np.ndarray, target: np.ndarray) -> np.ndarray:
    """(4, 4) OpenCV camera pose at ``position`` looking at ``target`` with the world's z up."""
    z = target - position
    z = z / np.linalg.norm(z)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x = x / np.linalg.norm(x)
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x, y, z])
    T[:3, 3] = position
    return T


def project(points_w: np.ndarray, T_w_c: np.ndarray, K: CameraIntrinsics) -> tuple[np.ndarray, np.ndarray]:
    """Pixel coordinates (M, 2) as (u, v) and depths (M,) of world points."""
    local = (points_w - T_w_c[:3, 3]) @ T_w_c[:3, :3]
    z = local[:, 2]
    u = K.fx * local[:, 0] / z + K.cx
    v = K.fy * local[:, 1] / z + K.cy
    return np.column_stack([u, v]), z


def back_project(depth: np.ndarray, mask: np.ndarray, T_w_c: np.ndarray, K: CameraIntrinsics) -> np.ndarray:
    """World points (M, 3) of the masked pixels with valid depth, row-major order."""
    v, u = np.nonzero(mask & (depth > 0))
    z = depth[v, u].astype(float)
    local = np.column_stack([(u - K.cx) * z / K.fx, (v - K.cy) * z / K.fy, z])
    return local @ T_w_c[:3, :3].T + T_w_c[:3, 3]


class SceneRenderer:
    """Renders RGB, depth and geom ids of a MuJoCo scene from arbitrary camera poses."""

    def __init__(self, model: mujoco.MjModel, width: int, height: int, fovy_deg: float | None = None) -> None:
        self.model = model
        # MuJoCo's free cameras use the model's global field of view: set while this renderer
        # lives, restored on close (the model is shared with the later stages)
        self._model_fovy = float(model.vis.global_.fovy)
        if fovy_deg is not None:
            model.vis.global_.fovy = fovy_deg
        self.renderer = mujoco.Renderer(model, height, width)
        self.intrinsics = CameraIntrinsics.from_fovy(width, height, float(model.vis.global_.fovy))

    def close(self) -> None:
        self.renderer.close()
        self.model.vis.global_.fovy = self._model_fovy

    def capture(self, data: mujoco.MjData, T_w_c: np.ndarray, view_id: int) -> CameraView:
        """Render one view; the camera is a MuJoCo free camera aligned with ``T_w_c``."""
        started = time.perf_counter()
        camera = _free_camera(T_w_c)
        r = self.renderer
        r.update_scene(data, camera=camera)
        rgb = r.render().copy()
        r.enable_depth_rendering()
        r.update_scene(data, camera=camera)
        depth = r.render().copy()
        r.disable_depth_rendering()
        r.enable_segmentation_rendering()
        r.update_scene(data, camera=camera)
        seg = r.render().copy()
        r.disable_segmentation_rendering()
        ids = np.where(seg[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM), seg[..., 0], -1)
        depth = np.where((ids >= 0) & (depth < 0.99 * self.model.vis.map.zfar * self.model.stat.extent), depth, 0.0)
        return CameraView(view_id, rgb, depth.astype(np.float32), ids, T_w_c, self.intrinsics,
                          time.perf_counter() - started)


def _free_camera(T_w_c: np.ndarray, distance: float = 1.0) -> mujoco.MjvCamera:
    """A MuJoCo free camera at ``T_w_c``'s position looking along its z axis."""
    forward = T_w_c[:3, 2]
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_FREE
    camera.lookat[:] = T_w_c[:3, 3] + distance * forward
    camera.distance = distance
    camera.azimuth = float(np.rad2deg(np.arctan2(forward[1], forward[0])))
    camera.elevation = float(np.rad2deg(np.arcsin(np.clip(forward[2], -1.0, 1.0))))
    return camera
