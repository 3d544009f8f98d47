"""An episode's scene: the task's options and the seeded draw of object, goal, obstacles and robot placement."""

from collabot.scene.sampling import (
    ROOM_HALF_M,
    Scene,
    StaticBox,
    episode_seed,
    experiment_seeds,
    instance_seed,
    sample_scene,
)

__all__ = ["ROOM_HALF_M", "Scene", "StaticBox", "episode_seed", "experiment_seeds", "instance_seed", "sample_scene"]
