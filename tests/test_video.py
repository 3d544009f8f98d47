"""The rollout video writer renders the room camera without robosuite's own renderer."""

from __future__ import annotations

import imageio.v2 as imageio
import mujoco
import numpy as np
import pytest

from collabot.sim.env import make_env
from collabot.sim.video import VideoRecorder, write_mp4

pytestmark = pytest.mark.slow


@pytest.mark.parametrize("suffix", [".gif", ".mp4"])
def test_recorder_writes_a_readable_video(tmp_path, scene, task_config, stages, suffix):
    env = make_env(scene, task_config.robot, stages.sim)
    path = tmp_path / f"episode{suffix}"
    with VideoRecorder(env, path, width=160, height=120) as recorder:
        for k in range(4):
            recorder.capture(0.1 * k)
            for _ in range(100):  # uncontrolled arms sag, so frames differ (GIF merges equal frames)
                mujoco.mj_step(env.mj_model, env.mj_data)
    frames = imageio.mimread(path)
    assert len(frames) == 4 and frames[0].shape[:2] == (120, 160)
    assert frames[0].std() > 5  # an actual picture of the room, not a blank frame
    assert [p.name for p in tmp_path.iterdir()] == [path.name]


def test_mp4_frames_of_odd_size_are_padded_to_even_and_read_back(tmp_path):
    frames = [np.full((121, 161, 3), 40 * k, dtype=np.uint8) for k in range(5)]
    write_mp4(tmp_path / "odd.mp4", frames, fps=10)
    back = imageio.mimread(tmp_path / "odd.mp4")
    assert len(back) == 5 and back[0].shape[:2] == (122, 162)
    assert abs(float(back[3].mean()) - 120.0) < 3.0  # the frames in order, not re-encoded beyond recognition
