"""One compiled environment per episode scene, shared by perception, planning and the rollout.

Building the robosuite model of a scene (robots merged into the room, four MuJoCo compiles) takes
0.5–2 s; resetting a built one takes about 10 ms. The stages of an episode run one after another
in one worker, so each checks the scene's environment out of a small per-process pool and returns
it; the next stage gets it back reset (``mj_resetData``, robosuite's initial joints, our gains and
solver settings), in the state a fresh build starts in.

An environment is checked out by one user at a time (two threads asking for the same scene get
two), and one whose compiled model was changed for good (a perturbed object) is not returned.

robosuite's environments hold reference cycles, so one dropped lingers, with its MuJoCo model and
data (about 0.3 GB resident, 1.5 GB of address space), until Python's full collection runs, which
a long-lived process with many objects does rarely: six builds without one grew a process by 0.9
GB, and a whole test session reached 19 GB of address space, where forking it failed. The pool
therefore collects when it lets an environment go.
"""

from __future__ import annotations

import gc
import hashlib
import json
import threading
from collections import OrderedDict
from collections.abc import Iterator
from contextlib import AbstractContextManager, contextmanager

from collabot.artifacts import to_jsonable
from collabot.robots.options import RobotSpecConfig
from collabot.scene import Scene
from collabot.sim.env import CollaborativeCarryEnv, make_env
from collabot.sim.options import SimOptions

POOL_SIZE = 1  # environments kept per process: the episode at hand (one of N = 3 holds about 0.45 GB)


class EnvPool:
    """Built environments by scene key, least recently returned first out."""

    def __init__(self, size: int = POOL_SIZE) -> None:
        self.size = size
        self._idle: OrderedDict[str, CollaborativeCarryEnv] = OrderedDict()
        self._lock = threading.Lock()
        self.builds = 0
        self.reuses = 0

    @contextmanager
    def checkout(self, scene: Scene, robot: RobotSpecConfig, sim: SimOptions,
                 keep: bool = True) -> Iterator[CollaborativeCarryEnv]:
        """A reset environment of the scene, returned to the pool afterwards unless ``keep`` is False
        (the caller changes the compiled model)."""
        key = scene_key(scene, robot, sim)
        with self._lock:
            env = self._idle.pop(key, None)
        if env is None:
            env = make_env(scene, robot, sim)
            self.builds += 1
        else:
            env.reset()
            self.reuses += 1
        try:
            yield env
        finally:
            dropped = [env]
            if keep:  # a stage failure leaves the data mid-use, which the next reset clears
                with self._lock:
                    self._idle[key] = env
                    dropped = [self._idle.popitem(last=False)[1] for _ in range(len(self._idle) - self.size)]
            del env
            _release(dropped)

    def clear(self) -> None:
        with self._lock:
            dropped = list(self._idle.values())
            self._idle.clear()
        _release(dropped)


def _release(envs: list[CollaborativeCarryEnv]) -> None:
    """Close environments the pool lets go and collect them now (see the module's note)."""
    if not envs:
        return
    for env in envs:
        env.close()
    envs.clear()
    gc.collect()


def scene_key(scene: Scene, robot: RobotSpecConfig, sim: SimOptions) -> str:
    """What the compiled environment depends on: the scene, the robot model and the physics options."""
    payload = json.dumps([to_jsonable(scene), robot.model_dump(mode="json"), sim.model_dump(mode="json")],
                         sort_keys=True)
    return hashlib.sha256(payload.encode()).hexdigest()


POOL = EnvPool()
"""This process's pool (each worker process has its own)."""


def scene_env(scene: Scene, robot: RobotSpecConfig, sim: SimOptions,
              keep: bool = True) -> AbstractContextManager[CollaborativeCarryEnv]:
    """``POOL.checkout``: the scene's environment for the duration of a ``with`` block."""
    return POOL.checkout(scene, robot, sim, keep)
