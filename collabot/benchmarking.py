"""Micro-benchmarks of the library calls an episode spends its time in, as named nightly figures.

Each benchmark times one call on fixed inputs drawn from fixed seeds, so two nights differ only
in the code and the machine, never in the problem. A figure says which way is better through its
``kind``: ``seconds`` (lower is better, a median wall time), ``speed`` (higher is better, a rate
such as the physics' real-time factor) or ``success`` (higher is better, a fraction of episodes).
The scripts under ``benchmarks/`` sweep the same calls more widely for people; these are the few
points a nightly run tracks.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Literal

import numpy as np

from collabot.pipeline.options import StageOptions
from collabot.scene.options import TaskConfig

FigureKind = Literal["success", "seconds", "speed"]
DIRECTIONS: dict[FigureKind, Literal["lower", "higher"]] = {"success": "higher", "seconds": "lower",
                                                            "speed": "higher"}

# The TABLE-2 task (the defaults of TaskConfig are its parameters), so no config file is read.
_TASK = TaskConfig(name="table2", instruction="Lift the table, move it one metre and turn it by thirty degrees.")
_SCENE_SEED = 3
_GRASP_SOLVES_PER_REPEAT = 20  # one SOCP takes milliseconds: a batch keeps the clock's noise out
_HOLD_SIM_S = 1.0  # simulated seconds per rollout repeat


@dataclass(frozen=True)
class Figure:
    """One measured number of a nightly run and which way is better (``DIRECTIONS[kind]``).

    A success rate keeps its episodes' ``outcomes`` (in task, episode order), so that two nights of
    the same suite are compared episode by episode, not by their rates alone.
    """

    value: float
    kind: FigureKind
    outcomes: tuple[bool, ...] = ()

    @property
    def direction(self) -> Literal["lower", "higher"]:
        return DIRECTIONS[self.kind]


def wall_times(run: Callable[[], object], repeats: int,
               sync: Callable[[], object] | None = None) -> tuple[object, list[float]]:
    """The result of one untimed warm-up call of ``run`` and the wall times [s] of ``repeats`` more.

    First calls compile solvers and fill caches, which is not what a benchmark tracks. ``sync``
    runs inside each timed span after the call (``torch.cuda.synchronize`` for asynchronous GPU work).
    """
    result = run()
    times = []
    for _ in range(repeats):
        started = time.perf_counter()
        run()
        if sync is not None:
            sync()
        times.append(time.perf_counter() - started)
    return result, times


def _median_seconds(run: Callable[[], object], repeats: int) -> float:
    """Median wall time of ``run`` over ``repeats`` calls after a warm-up."""
    return statistics.median(wall_times(run, repeats)[1])


def grasp_metrics(repeats: int) -> Figure:
    """Seconds per ω / MSV / f_max evaluation of two rim pinches on a 1.2 × 0.8 m top (the SOCP
    the grasp stages and Table I solve), re-solving the cached problem with new geometry."""
    from collabot.grasping.grasp import GraspPose
    from collabot.grasping.metrics import evaluate_grasps

    rng = np.random.default_rng(0)
    normals = np.array([[0.0, 0.0, -1.0], [0.0, 0.0, 1.0]])

    def solve_batch() -> None:  # drawing the pinches takes microseconds, a solve milliseconds
        for _ in range(_GRASP_SOLVES_PER_REPEAT):
            rim = [(0.6 * np.cos(a), 0.4 * np.sin(a)) for a in rng.uniform(0, 2 * np.pi, 2)]
            grasps = [GraspPose(np.eye(4), 0.03, np.array([[x, y, 0.015], [x, y, -0.015]]), normals) for x, y in rim]
            evaluate_grasps(grasps, np.zeros(3), 8.0, 0.5)

    return Figure(_median_seconds(solve_batch, repeats) / _GRASP_SOLVES_PER_REPEAT, "seconds")


def object_path(repeats: int) -> Figure:
    """Median seconds of stage 2's OMPL object path (RRT* in the reduced SE(2) space): the
    TABLE-2 table of seed 3 carried 3.6 m past a 0.4 × 0.6 m crate while turning 30°, as in
    ``benchmarks/object_path.py``, one OMPL seed per repeat. The scene as sampled has nothing in
    the way, and its straight connection would time a collision check rather than the search."""
    from collabot.geometry import make_transform, rotation_about_z
    from collabot.planning.object_path import CarryProblem, ObjectPathOptions, plan_object_path_ompl
    from collabot.scene import StaticBox, sample_scene

    scene = sample_scene(_TASK, _SCENE_SEED)
    crate = StaticBox("crate", np.array([0.0, 0.0, 0.3]), np.array([0.2, 0.3, 0.3]))
    problem = CarryProblem(scene.object, make_transform(np.eye(3), np.array([-1.8, 0.0, 0.0])),
                           make_transform(rotation_about_z(np.pi / 6), np.array([1.8, 0.0, 0.0])), (crate,))
    seeds = iter(range(1, repeats + 2))
    return Figure(_median_seconds(
        lambda: plan_object_path_ompl(problem, scene.lift_m, ObjectPathOptions(seed=next(seeds))), repeats), "seconds")


def toppra(repeats: int) -> Figure:
    """Median seconds of TOPP-RA timing a shared 50-waypoint path of two 9-joint robots (the
    carry's timing, stage 2)."""
    from collabot.planning.timing import JointLimits, time_shared_path

    s = np.linspace(0.0, 1.0, 50)[:, None, None]
    robot, joint = np.arange(2)[None, :, None], np.arange(9)[None, None, :]
    path = 0.4 * np.sin(2 * np.pi * s * (1 + 0.1 * joint) + robot) + 0.3 * s * (joint % 3 + robot)
    limits = JointLimits.for_robot(SimpleNamespace(num_joints=9))  # only the joint count is read
    return Figure(_median_seconds(lambda: time_shared_path(path, [limits, limits]), repeats), "seconds")


def rollout(repeats: int) -> Figure:
    """Real-time factor (simulated per wall-clock second) of the rollout's physics loop: the two
    TABLE-2 robots hold their home posture under the joint trackers (``JointTracker.apply`` +
    ``mj_step``, payload feed-forward every 10 steps), no cameras; median over repeats."""
    import mujoco

    from collabot.planning.context import PlanningContext
    from collabot.scene import sample_scene
    from collabot.sim.env import make_env
    from collabot.sim.tracking import JointTracker

    scene = sample_scene(_TASK, _SCENE_SEED)
    env = make_env(scene, _TASK.robot, StageOptions().sim)
    q_home = PlanningContext.from_env(env).q_home
    tracker = JointTracker(env)
    model, data = env.mj_model, env.mj_data
    steps = int(_HOLD_SIM_S / model.opt.timestep)
    zero, grip, payload = np.zeros_like(q_home), np.zeros(len(q_home)), np.zeros((len(q_home), 3))

    def hold() -> None:
        for step in range(steps):
            if step % 10 == 0:
                tracker.update_dynamics(payload)
            tracker.apply(q_home, zero, grip, model.opt.timestep)
            mujoco.mj_step(model, data)

    return Figure(_HOLD_SIM_S / _median_seconds(hold, repeats), "speed")


# keyed by the names ``NightlyConfig.micro`` accepts (``collabot.config.MicroBenchmark``)
MICRO_BENCHMARKS: dict[str, Callable[[int], Figure]] = {
    "grasp_metrics": grasp_metrics, "object_path": object_path, "toppra": toppra, "rollout": rollout,
}
