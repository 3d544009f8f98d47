"""The object's local frame drawn on a camera view, so a model can answer constraints in that frame.

The constraints prompt speaks of the object's x, y and z axes; the model can only map them to the
object if it sees them. Each axis is a line from the frame's origin to ``length_m`` along it, red,
green and blue for x, y and z, over a dark outline and with its letter past the tip so it reads on
any background. The axis farthest from the camera is drawn first, so nearer axes cross over it.
"""

from __future__ import annotations

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from collabot.perception.camera import CameraIntrinsics, project

AXES = (("x", (255, 0, 0)), ("y", (0, 200, 0)), ("z", (0, 80, 255)))
"""Each axis's letter and colour, in the order of the frame's columns."""
LINE_WIDTH = 3  # [px]
OUTLINE_WIDTH = 2  # [px] of dark border on each side of a line
LABEL_GAP = 10  # [px] from an axis tip to its letter's centre
FONT_SIZE = 14  # [px]


def axis_tips(T_w_o: np.ndarray, T_w_c: np.ndarray, intrinsics: CameraIntrinsics,
              length_m: float = 0.3) -> tuple[np.ndarray, np.ndarray]:
    """Pixels (4, 2) and depths (4,) of the frame's origin and its x, y, z tips, in that order."""
    points = T_w_o[:3, 3] + length_m * np.vstack([np.zeros(3), T_w_o[:3, :3].T])
    return project(points, T_w_c, intrinsics)


def draw_object_frame(rgb: np.ndarray, T_w_o: np.ndarray, T_w_c: np.ndarray, intrinsics: CameraIntrinsics,
                      length_m: float = 0.3) -> np.ndarray:
    """``rgb`` (H, W, 3) with the object frame ``T_w_o`` drawn as seen by the camera at ``T_w_c``.

    An axis whose origin or tip lies behind the camera is left out: its projection would be mirrored.
    """
    image = Image.fromarray(np.ascontiguousarray(rgb))
    draw = ImageDraw.Draw(image)
    font = ImageFont.load_default(size=FONT_SIZE)
    uv, depth = axis_tips(T_w_o, T_w_c, intrinsics, length_m)
    if depth[0] <= 0:
        return np.asarray(image)
    origin = tuple(uv[0])
    for index in sorted(range(1, 4), key=lambda i: -depth[i]):
        if depth[index] <= 0:
            continue
        tip = tuple(uv[index])
        name, color = AXES[index - 1]
        draw.line([origin, tip], fill=(0, 0, 0), width=LINE_WIDTH + 2 * OUTLINE_WIDTH)
        draw.line([origin, tip], fill=color, width=LINE_WIDTH)
        direction = uv[index] - uv[0]
        norm = float(np.linalg.norm(direction))
        if norm > 0:
            label = uv[index] + LABEL_GAP * direction / norm
            draw.text(tuple(label), name, font=font, fill=color, stroke_width=2,
                      stroke_fill=(0, 0, 0), anchor="mm")
    return np.asarray(image)
