"""One selector's choice on one scene, judged by the grasp metrics (paper Table I).

Selectors see what the pipeline sees (the perceived centre of mass); the metrics judge the
chosen set against the object's true mass and centre of mass, in the gravity direction of its
initial pose. ``optimal`` is the exception on the first count: it is the reference ceiling on
f_max, so it enumerates with the true centre of mass, and no selector can beat it on the metric
it optimises.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from collabot.grasping.grasp import Candidate
from collabot.grasping.metrics import CarryLoad, evaluate_grasps
from collabot.grasping.options import CarryOptions
from collabot.grasping.selectors import select_grasps
from collabot.scene import Scene

ORACLE_SELECTORS = frozenset({"optimal"})  # selectors given the true centre of mass


@dataclass(frozen=True)
class ScoredSelection:
    """The labels a selector chose, the chosen set's metrics and how long the choice took [s]."""

    selector: str
    labels: tuple[int, ...]
    omega: float
    msv: float
    f_max: float
    status: str
    seconds: float

    @property
    def feasible(self) -> bool:
        return self.status == "optimal" and bool(np.isfinite(self.f_max))


def gravity_in_object(scene: Scene) -> np.ndarray:
    """(3,) unit gravity direction in the frame of the object at p_init."""
    return scene.T_w_init[:3, :3].T @ np.array([0.0, 0.0, -1.0])


def score_labels(scene: Scene, candidates: list[Candidate], labels: tuple[int, ...], selector: str,
                 friction: float, seconds: float = 0.0, carry: CarryOptions | None = None) -> ScoredSelection:
    """ω, MSV and f_max of the candidates ``labels`` with the object's true mass, centre of mass and
    (for ``carry``'s accelerations) inertia."""
    by_label = {c.label: c for c in candidates}
    down = gravity_in_object(scene)
    load = None
    if carry is not None:
        radius = float(np.sqrt(down @ scene.object.inertia @ down / scene.object.mass))
        load = CarryLoad.bounded(carry.acceleration_mps2, carry.angular_acceleration_radps2, radius)
    metrics = evaluate_grasps([by_label[label].grasp for label in labels], scene.object.center_of_mass,
                              scene.object.mass, friction, gravity_o=down, carry=load)
    return ScoredSelection(selector, tuple(labels), metrics.omega, metrics.msv, metrics.f_max, metrics.status,
                           seconds)


def select_and_score(scene: Scene, com_o: np.ndarray, candidates: list[Candidate], selector: str,
                     friction: float, carry: CarryOptions | None = None) -> ScoredSelection:
    """Run the model-free ``selector`` (seeded by the scene) and score its choice.

    Raises:
        StageFailure: ``local_grasp`` when there are fewer than N candidates.
    """
    rng = np.random.default_rng([scene.seed, 2])  # the episode pipeline's selection stream
    com = scene.object.center_of_mass if selector in ORACLE_SELECTORS else com_o
    started = time.perf_counter()
    selection = select_grasps(selector, candidates, scene.num_robots, com, rng, friction, carry=carry)
    return score_labels(scene, candidates, selection.labels, selector, friction, time.perf_counter() - started,
                        carry)
