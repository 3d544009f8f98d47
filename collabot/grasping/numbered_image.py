"""The numbered image a selector (or a VLM) reads: K candidates drawn on one camera view.

Each candidate gets a marker at its grasp point and its label 1..K beside it. Labels are placed
at the first of 24 positions around the marker (three rings) whose box overlaps no other label or marker
and stays inside the image, in white with a dark outline so they read on any background.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from io import BytesIO
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from collabot.grasping.grasp import Candidate
from collabot.perception.camera import CameraIntrinsics, project

MARKER_RADIUS = 4  # [px]
FONT_SIZE = 14  # [px]
# label centres tried around a marker [px], nearest ring first
OFFSETS = [(scale * dx, scale * dy) for scale in (1, 2, 3)
           for dx, dy in ((9, -9), (9, 7), (-9, -9), (-9, 7), (0, -14), (0, 12), (14, -1), (-14, -1))]


@dataclass(frozen=True)
class NumberedImage:
    """The annotated image and, per label, the grasp point's pixel and the label's box (x0, y0, x1, y1)."""

    image: np.ndarray
    pixels: dict[int, tuple[float, float]]
    boxes: dict[int, tuple[int, int, int, int]]


@dataclass(frozen=True)
class NumberedCandidates:
    """A stored numbered image: the PNG's path and, per label (as text), its grasp pixel and label box."""

    png_file: str
    pixels: dict[str, tuple[float, float]]
    boxes: dict[str, tuple[int, int, int, int]]

    @classmethod
    def of(cls, numbered: NumberedImage, png_file: str) -> NumberedCandidates:
        return cls(png_file, {str(k): v for k, v in numbered.pixels.items()},
                   {str(k): v for k, v in numbered.boxes.items()})


def _overlaps(a: tuple[int, int, int, int], b: tuple[int, int, int, int]) -> bool:
    return not (a[2] <= b[0] or b[2] <= a[0] or a[3] <= b[1] or b[3] <= a[1])


def draw_numbered_candidates(
    rgb: np.ndarray, candidates: Sequence[Candidate], T_w_o: np.ndarray, T_w_c: np.ndarray, K: CameraIntrinsics,
) -> NumberedImage:
    """Draw every candidate's label on ``rgb`` (H, W, 3) as seen by the camera at ``T_w_c``."""
    image = Image.fromarray(np.ascontiguousarray(rgb))
    draw = ImageDraw.Draw(image)
    font = ImageFont.load_default(size=FONT_SIZE)
    points = np.array([(T_w_o @ c.grasp.T_o_g)[:3, 3] for c in candidates])
    uv, depth = project(points, T_w_c, K)
    markers = [(int(u) - MARKER_RADIUS, int(v) - MARKER_RADIUS, int(u) + MARKER_RADIUS, int(v) + MARKER_RADIUS)
               for u, v in uv]
    taken: list[tuple[int, int, int, int]] = list(markers)
    pixels, boxes = {}, {}
    for candidate, (u, v), marker, z in zip(candidates, uv, markers, depth, strict=True):
        if z <= 0:
            continue
        draw.ellipse(marker, fill=(255, 60, 40), outline=(0, 0, 0))
        text = str(candidate.label)
        placed = None
        for dx, dy in OFFSETS:
            x0, y0, x1, y1 = draw.textbbox((u + dx, v + dy), text, font=font, stroke_width=2, anchor="mm")
            box = (int(x0), int(y0), int(np.ceil(x1)), int(np.ceil(y1)))
            inside = box[0] >= 0 and box[1] >= 0 and box[2] <= image.width and box[3] <= image.height
            if inside and not any(_overlaps(box, other) for other in taken if other is not marker):
                placed = (u + dx, v + dy, box)
                break
        if placed is None:  # crowded: fall back to the first position; the JSON still has the pixel
            x0, y0, x1, y1 = draw.textbbox((u + OFFSETS[0][0], v + OFFSETS[0][1]), text, font=font, stroke_width=2,
                                           anchor="mm")
            placed = (u + OFFSETS[0][0], v + OFFSETS[0][1], (int(x0), int(y0), int(np.ceil(x1)), int(np.ceil(y1))))
        draw.text(placed[:2], text, font=font, fill=(255, 255, 255), stroke_width=2, stroke_fill=(0, 0, 0),
                  anchor="mm")
        taken.append(placed[2])
        pixels[candidate.label] = (float(u), float(v))
        boxes[candidate.label] = placed[2]
    return NumberedImage(np.asarray(image), pixels, boxes)


def png_bytes(rgb: np.ndarray) -> bytes:
    """An (H, W, 3) uint8 image as PNG bytes."""
    buffer = BytesIO()
    Image.fromarray(np.ascontiguousarray(rgb)).save(buffer, format="PNG")
    return buffer.getvalue()


def read_png(path: Path) -> np.ndarray:
    """An (H, W, 3) uint8 image from a PNG file."""
    with Image.open(path) as image:
        return np.asarray(image.convert("RGB"))
