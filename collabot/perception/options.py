"""How the perception stage obtains the object point cloud."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, model_validator

from collabot.options import FieldError, NonNegativeFloat, StrictModel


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
    # sensor errors of the cameras source (robustness studies; collabot/perception/sensor_noise.py):
    # Gaussian depth noise, and the error of the camera poses the robots believe (per axis, and an angle)
    depth_noise_std_m: NonNegativeFloat = 0.0
    camera_pose_noise_m: NonNegativeFloat = 0.0
    camera_pose_noise_deg: NonNegativeFloat = 0.0

    @model_validator(mode="after")
    def _checkpoint_given(self) -> PerceptionOptions:
        """Without a checkpoint the clipseg segmenter fails in the first episode's perception."""
        if self.source == "cameras" and self.segmenter == "clipseg" and not self.open_vocab_checkpoint:
            raise FieldError("open_vocab_checkpoint", "segmenter clipseg needs the path of a local CLIPSeg "
                                                      "save_pretrained folder")
        return self
