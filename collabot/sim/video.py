"""Offscreen video of a rollout from the room's overview camera (mp4 via ffmpeg, or gif)."""

from __future__ import annotations

from pathlib import Path

import imageio.v2 as imageio
import mujoco
import numpy as np

from collabot.sim.env import CollaborativeCarryEnv


class VideoRecorder:
    """Collects frames on ``capture`` and writes them when the context closes.

    Args:
        env: the environment being simulated.
        path: ``.mp4`` or ``.gif`` output.
        fps: frames per second of the file (frames are captured every 1/fps of simulated time).
    """

    def __init__(self, env: CollaborativeCarryEnv, path: Path, width: int = 480, height: int = 360,
                 fps: int = 10, camera: str = "overview") -> None:
        self.env, self.path, self.fps, self.camera = env, Path(path), fps, camera
        self.renderer = mujoco.Renderer(env.mj_model, height, width)
        self.frames: list[np.ndarray] = []

    def capture(self, sim_time: float) -> None:
        self.renderer.update_scene(self.env.mj_data, camera=self.camera)
        self.frames.append(self.renderer.render().copy())

    def __enter__(self) -> VideoRecorder:
        return self

    def __exit__(self, *exc) -> None:
        self.renderer.close()
        if exc[0] is None and self.frames:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            tmp = self.path.with_name(f".{self.path.stem}.tmp{self.path.suffix}")
            if self.path.suffix.lower() == ".gif":
                imageio.mimsave(tmp, self.frames, duration=1.0 / self.fps, loop=0)
            else:
                imageio.mimsave(tmp, self.frames, fps=self.fps, macro_block_size=8)
            tmp.replace(self.path)
