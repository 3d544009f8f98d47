"""How the perception stage obtains the object point cloud."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field

from collabot.options import NonNegativeFloat, StrictModel


class PerceptionOptions(StrictModel):
    """How the object point cloud is obtained.

    ``cameras``: RGB-D from every robot's mast camera, segmented by ``segmenter`` and fused.
    ``mesh``: surface samples of the true object (a labelled shortcut for isolating later stages).
    """

    source: Literal["cameras", "mesh"] = "cameras"
    segmenter: Literal["geometric", "oracle", "clipseg"] = "geometric"
    # clipseg: a local CLIPSeg save_pretrained folder (collabot/perception/open_vocab.py)
    open_vocab_checkpoint: str = ""
    open_vocab_threshold: Annotated[float, Field(gt=0, lt=1)] = 0.5
    image_width: Annotated[int, Field(ge=32)] = 320
    image_height: Annotated[int, Field(ge=32)] = 240
    fovy_deg: Annotated[float, Field(gt=10, lt=150)] = 60.0  # vertical field of view of the mast cameras
    camera_height_m: Annotated[float, Field(gt=0.2, lt=2.5)] = 1.6  # mast camera mount above the floor
    # simulator: camera poses as the robots know them; colmap: estimated from the images (robot 0's
    # pose known, a sweep of frames between the robots, pycolmap features + PnP on depth), for real data
    camera_poses: Literal["simulator", "colmap"] = "simulator"
    num_points: Annotated[int, Field(ge=100)] = 6000  # mesh source only
    noise_std_m: NonNegativeFloat = 0.002  # mesh source only
