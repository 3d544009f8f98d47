"""The fused object point cloud and its first source: samples of the object's surface.

``source: mesh`` stands in for camera capture + segmentation + fusion until those stages exist;
it is labelled as such in every result so that no table mistakes it for perception from images.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from collabot.objects import ObjectModel


@dataclass(frozen=True)
class PointCloud:
    """Points with unit outward normals in the world frame.

    Attributes:
        points: (M, 3) [m].
        normals: (M, 3) unit vectors.
        view_ids: (M,) index of the view each point came from (0 for mesh samples).
        source: how the cloud was obtained.
    """

    points: np.ndarray
    normals: np.ndarray
    view_ids: np.ndarray
    source: str

    @property
    def centroid(self) -> np.ndarray:
        return self.points.mean(axis=0)

    def transformed(self, T: np.ndarray) -> PointCloud:
        """The same cloud in another frame: points and normals mapped by the (4, 4) rigid transform ``T``."""
        R, t = T[:3, :3], T[:3, 3]
        return PointCloud(self.points @ R.T + t, self.normals @ R.T, self.view_ids, self.source)


def sample_object_cloud(
    obj: ObjectModel, T_w_o: np.ndarray, num_points: int, noise_std: float, rng: np.random.Generator
) -> PointCloud:
    """Area-weighted surface samples of the object's exposed faces, with Gaussian position noise.

    Faces resting on the floor (z = 0) are not visible to any camera and are left out.

    Args:
        obj: the object.
        T_w_o: (4, 4) object pose.
        num_points: number of samples.
        noise_std: standard deviation of the position noise [m].
        rng: random generator.
    """
    mesh = obj.mesh()
    faces_z = mesh.triangles[:, :, 2]
    exposed = ~np.all(np.abs(faces_z) < 1e-9, axis=1)
    triangles = mesh.triangles[exposed]
    normals = mesh.face_normals[exposed]
    areas = mesh.area_faces[exposed]
    chosen = rng.choice(len(triangles), size=num_points, p=areas / areas.sum())
    u, v = rng.random(num_points), rng.random(num_points)
    flip = u + v > 1.0
    u[flip], v[flip] = 1.0 - u[flip], 1.0 - v[flip]
    tri = triangles[chosen]
    local = tri[:, 0] + u[:, None] * (tri[:, 1] - tri[:, 0]) + v[:, None] * (tri[:, 2] - tri[:, 0])
    local = local + rng.normal(0.0, noise_std, size=local.shape)
    R, p = T_w_o[:3, :3], T_w_o[:3, 3]
    return PointCloud(
        points=local @ R.T + p,
        normals=normals[chosen] @ R.T,
        view_ids=np.zeros(num_points),
        source="mesh",
    )
