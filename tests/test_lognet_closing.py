"""LoGNet's closing step: pads settle square on the faces they meet, unseen faces are inferred."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from collabot.lognet.closing import close_on_cloud
from collabot.robots.gripper import ROBOTIQ_2F85

THICKNESS = 0.03  # a board 3 cm thick, its faces at z = ±0.015, its rim at x = 0.05


def board(faces: tuple[str, ...], rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Points and outward normals of the board's ``top``, ``bottom`` and ``rim``, 2 mm apart."""
    parts = []
    grid = np.stack(np.meshgrid(np.arange(-0.1, 0.05, 0.002), np.arange(-0.1, 0.1, 0.002)), -1).reshape(-1, 2)
    for face in faces:
        if face in ("top", "bottom"):
            z = THICKNESS / 2 if face == "top" else -THICKNESS / 2
            points = np.column_stack([grid, np.full(len(grid), z)])
            normals = np.tile([0.0, 0.0, np.sign(z)], (len(grid), 1))
        else:
            yz = np.stack(np.meshgrid(np.arange(-0.1, 0.1, 0.002), np.arange(-0.015, 0.0151, 0.002)), -1).reshape(-1, 2)
            points = np.column_stack([np.full(len(yz), 0.05), yz])
            normals = np.tile([1.0, 0.0, 0.0], (len(yz), 1))
        parts.append((points + rng.normal(0, 2e-4, points.shape), normals))
    return np.concatenate([p for p, _ in parts]), np.concatenate([n for _, n in parts])


def pinch(tilt_deg: float, centre_z: float = 0.0) -> np.ndarray:
    """A grasp approaching the rim along −x, closing along z tilted by ``tilt_deg`` about x."""
    pose = np.eye(4)
    pose[:3, :3] = np.column_stack([[-1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]])
    pose[:3, :3] = Rotation.from_euler("x", tilt_deg, degrees=True).as_matrix() @ pose[:3, :3]
    pose[:3, 3] = (0.035, 0.0, centre_z)
    return pose


ABOVE = np.array([[0.3, 0.0, 1.0]])  # a camera above the board and outside its rim: it sees the top and the rim


def close(faces: tuple[str, ...], pose: np.ndarray, viewpoints: np.ndarray | None = ABOVE):
    points, normals = board(faces, np.random.default_rng(0))
    return close_on_cloud(pose, points, normals, cKDTree(points), ROBOTIQ_2F85, 0.5, viewpoints=viewpoints)[0]


@pytest.mark.parametrize("faces", [("top", "bottom", "rim"), ("top", "rim"), ("top",)])
def test_a_tilted_pinch_settles_square_across_the_board(faces):
    closed = close(faces, pinch(20.0))
    assert closed is not None
    np.testing.assert_allclose(np.abs(closed.pose[:3, 1]), [0.0, 0.0, 1.0], atol=0.02)  # square to the faces
    np.testing.assert_allclose(closed.width, THICKNESS, atol=0.003)
    np.testing.assert_allclose(closed.pose[2, 3], 0.0, atol=0.002)  # centred between them
    np.testing.assert_allclose(closed.pose[:3, 0], [-1.0, 0.0, 0.0], atol=0.02)  # the predicted approach kept
    np.testing.assert_allclose(np.sort(closed.contacts[:, 2]), [-0.015, 0.015], atol=0.002)
    np.testing.assert_allclose(closed.inward[:, 2] * np.sign(closed.contacts[:, 2]), [-1.0, -1.0], atol=0.02)


def test_one_face_in_view_takes_the_width_the_network_predicted():
    """Only the top is seen: the unseen face is the top mirrored about the predicted centre."""
    closed = close(("top",), pinch(0.0, centre_z=0.005))
    assert closed is not None
    np.testing.assert_allclose(closed.width, 0.02, atol=0.002)  # 2 × (0.015 − 0.005)


def test_a_face_is_inferred_only_where_no_camera_could_see_it():
    assert close(("top", "rim"), pinch(0.0), viewpoints=None) is None  # a complete cloud: both faces or nothing
    assert close(("top", "bottom", "rim"), pinch(0.0), viewpoints=None) is not None
    below = np.array([[0.3, 0.0, -1.0]])  # a camera that would have seen the underside: it is not there
    assert close(("top", "rim"), pinch(0.0), viewpoints=np.concatenate([ABOVE, below])) is None


def test_a_pinch_with_nothing_square_to_it_or_nothing_in_reach_does_not_hold():
    assert close(("top", "bottom"), pinch(75.0)) is None  # the pads meet the faces edge-on
    far = pinch(0.0)
    far[:3, 3] = (0.5, 0.0, 0.0)
    assert close(("top", "bottom", "rim"), far) is None
