"""The numbered candidate image: every label inside the image, no two labels overlapping."""

from __future__ import annotations

import itertools
import json

import numpy as np
from PIL import Image

from collabot.artifacts import from_jsonable, to_jsonable
from collabot.grasping import ROBOTIQ_2F85, generate_edge_candidates
from collabot.grasping.numbered_image import NumberedCandidates, draw_numbered_candidates, png_bytes
from collabot.perception.camera import CameraIntrinsics, look_at, project


def test_labels_are_legible_and_pixels_match_the_projection(tmp_path, scene, cloud):
    candidates = generate_edge_candidates(cloud, scene.T_w_init, ROBOTIQ_2F85, 15, 0.05, 0.015, 0.5)
    K = CameraIntrinsics.from_fovy(320, 240, 60.0)
    T_w_c = look_at(np.array([2.2, -1.6, 1.6]), np.array([0.0, 0.0, 0.4]))
    rgb = np.full((240, 320, 3), 128, np.uint8)
    numbered = draw_numbered_candidates(rgb, candidates, scene.T_w_init, T_w_c, K)
    assert sorted(numbered.pixels) == list(range(1, len(candidates) + 1))
    for a, b in itertools.combinations(numbered.boxes.values(), 2):
        assert a[2] <= b[0] or b[2] <= a[0] or a[3] <= b[1] or b[3] <= a[1], (a, b)
    for x0, y0, x1, y1 in numbered.boxes.values():
        assert 0 <= x0 < x1 <= 320 and 0 <= y0 < y1 <= 240
    expected, _ = project(np.array([(scene.T_w_init @ c.grasp.T_o_g)[:3, 3] for c in candidates]), T_w_c, K)
    np.testing.assert_allclose([numbered.pixels[c.label] for c in candidates], expected)
    assert np.any(numbered.image != rgb)
    png = tmp_path / "view0.png"
    png.write_bytes(png_bytes(numbered.image))
    stored = from_jsonable(NumberedCandidates, json.loads(json.dumps(to_jsonable(NumberedCandidates.of(numbered,
                                                                                                       str(png))))))
    assert Image.open(stored.png_file).size == (320, 240)
    assert stored.pixels["1"] == tuple(numbered.pixels[1]) and stored.boxes["1"] == tuple(numbered.boxes[1])
