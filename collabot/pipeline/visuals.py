"""An episode's video (overview camera) and its image sheet, written next to the report."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import mujoco
import numpy as np

from collabot.artifacts import atomic_write_bytes
from collabot.grasping import Candidate
from collabot.grasping.numbered_image import png_bytes, read_png
from collabot.pipeline.episode_sheet import draw_episode_sheet
from collabot.pipeline.options import StageOptions
from collabot.pipeline.recovery import Recovery
from collabot.pipeline.steps import PlannedMotion, simulate
from collabot.robots.options import RobotSpecConfig
from collabot.scene import Scene
from collabot.sim.env_pool import scene_env
from collabot.sim.options import SimOptions


def render_overview(scene: Scene, robot: RobotSpecConfig, sim: SimOptions, width: int = 480,
                    height: int = 360) -> np.ndarray:
    """(H, W, 3) the initial scene from the room's overview camera."""
    with scene_env(scene, robot, sim) as env:
        renderer = mujoco.Renderer(env.mj_model, height, width)
        try:
            renderer.update_scene(env.mj_data, camera="overview")
            return renderer.render().copy()
        finally:
            renderer.close()


def write_episode_visuals(scene: Scene, motion: PlannedMotion | None, robot: RobotSpecConfig, stages: StageOptions,
                          candidates: Sequence[Candidate], chosen: Sequence[int], numbered_png: Path | None,
                          verdict: str, folder: Path, stem: str, recovery: Recovery | None = None) -> list[Path]:
    """``<stem>.mp4`` (the rollout replayed, when there was a plan) and ``<stem>.png`` (the sheet).

    The rollout is deterministic, so the replay (with the episode's perturbation, compliance and
    ``recovery``) shows the very episode the result describes.
    """
    sim = stages.sim
    folder = Path(folder)
    files = []
    if motion is not None:
        video = folder / f"{stem}.mp4"
        simulate(scene, motion, robot, sim, video, perturbation=stages.perturbation, compliance=stages.compliance,
                 recovery=recovery)
        files.append(video)
    numbered = read_png(numbered_png) if numbered_png is not None and numbered_png.is_file() else None
    poses = motion.plan.object_poses if motion is not None else None
    sheet = draw_episode_sheet(scene, render_overview(scene, robot, sim), numbered, candidates, chosen, poses, verdict)
    files.append(atomic_write_bytes(folder / f"{stem}.png", png_bytes(sheet)))
    return files
