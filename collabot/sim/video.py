"""Offscreen video of a rollout from the room's overview camera (mp4 via ffmpeg, or gif)."""

from __future__ import annotations

import subprocess
from pathlib import Path

import imageio.v2 as imageio
import imageio_ffmpeg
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
                write_mp4(tmp, self.frames, self.fps)
            tmp.replace(self.path)


def write_mp4(path: Path, frames: list[np.ndarray], fps: int) -> None:
    """H.264 mp4 of (H, W, 3) uint8 frames, through the ffmpeg binary imageio-ffmpeg ships.

    ffmpeg is started here rather than by imageio's writer, which spawns it with a ``preexec_fn``:
    that forces a full fork of this process, and a fork of a process holding many simulators'
    memory can fail for want of memory (``OSError: [Errno 12]``) where the spawn used here cannot.
    Frames are padded to even sizes, as yuv420p needs.
    """
    height, width = frames[0].shape[:2]
    pad = ((0, height % 2), (0, width % 2), (0, 0))
    raw = b"".join(np.ascontiguousarray(np.pad(f, pad, mode="edge")).tobytes() for f in frames)
    command = [imageio_ffmpeg.get_ffmpeg_exe(), "-y", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt", "rgb24",
               "-s", f"{width + width % 2}x{height + height % 2}", "-r", str(fps), "-i", "-", "-an",
               "-vcodec", "libx264", "-pix_fmt", "yuv420p", "-crf", "23", str(path)]
    done = subprocess.run(command, input=raw, capture_output=True, check=False)
    if done.returncode != 0:
        raise RuntimeError(f"ffmpeg could not write {path}: {done.stderr.decode(errors='replace').strip()}")
