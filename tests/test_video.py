"""The rollout video writer renders the room camera without robosuite's own renderer."""

from __future__ import annotations

import imageio.v2 as imageio
import mujoco
import pytest

from collabot.sim.env import make_env
from collabot.sim.video import VideoRecorder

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
