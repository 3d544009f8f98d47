"""Tasks of the grasp-selection tables: one selector's (or one VLM's) choice on one scene, scored."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from prefect import task

from collabot.errors import TransientFailure
from collabot.grasping import Candidate
from collabot.grasping.numbered_image import NumberedCandidates
from collabot.grasping.options import AnnotationOptions, CarryOptions, GraspOptions
from collabot.grasping.scoring import ScoredSelection, score_labels, select_and_score
from collabot.grasping.validity import check_candidates
from collabot.pipeline.ik_check import IKCheck, check_grasp_ik
from collabot.pipeline.steps import Perception
from collabot.pipeline.steps import ask_vlm as ask_provider
from collabot.planning.options import PlanningOptions
from collabot.robots.options import RobotSpecConfig
from collabot.scene import Scene
from collabot.sim.options import SimOptions
from collabot.store import ArtifactStore, load
from collabot.vlm.providers import ProviderConfig
from tasks.cache import cached_task_options

# vlm 3: a provider failure is no longer a cached vlm_error result (records of version 2 may hold one);
# score 2: the geometric selector ranks sets that keep the centre of mass near their hull first;
# score 3: and, among the sets whose bases can be parked, the balanced ones (BALANCED_M) first
VERSIONS = {"score": "3", "vlm": "3", "ik": "2", "candidate_check": "1"}


@task(name="score-selector", **cached_task_options("score", VERSIONS["score"]),
      task_run_name="score-{selector}")
def score_selector(store: ArtifactStore, scene_path: str, perception_path: str, candidates_path: str, selector: str,
                   friction: float, carry: CarryOptions) -> str:
    """A model-free selector's labels and their ω, MSV, f_max (true mass and centre of mass)."""
    scene, perception = load(scene_path, Scene), load(perception_path, Perception)
    candidates = load(candidates_path, list[Candidate])
    return store.pass_failure("score", scene, perception, candidates) or store.run(
        "score", lambda: select_and_score(scene.value, perception.value.center_of_mass_o, candidates.value,
                                          selector, friction, carry))


@task(name="ask-vlm", **cached_task_options("vlm", VERSIONS["vlm"]),
      task_run_name="ask-{provider.model}-{variant}")
def ask_vlm(store: ArtifactStore, scene_path: str, candidates_path: str, numbered_path: str, provider: ProviderConfig,
            variant: str, friction: float, carry: CarryOptions) -> str:
    """A VLM's choice among the numbered candidates (prompt ``variant``), scored like the selectors.

    No valid answer after the retries is a ``vlm_error`` result, not a crash. A provider failure
    (unreachable, timed out, key refused) raises ``TransientFailure``: the task run fails, so no cache
    record is written, the flow records ``vlm_error`` for this run only and the next run asks again.
    The provider's key never enters this task's inputs (only the name of its environment variable does).
    """
    scene, candidates = load(scene_path, Scene), load(candidates_path, list[Candidate])
    numbered = load(numbered_path, NumberedCandidates | None)
    return store.pass_failure("vlm", scene, candidates, numbered) or store.run(
        "vlm", lambda: _ask(scene.value, candidates.value, numbered.value, provider, variant, friction, carry))


def _ask(scene: Scene, candidates: list[Candidate], numbered: NumberedCandidates | None, provider: ProviderConfig,
         variant: str, friction: float, carry: CarryOptions) -> ScoredSelection:
    if numbered is None:
        raise ValueError("no numbered image (the VLM needs camera perception)")
    answer = ask_provider(scene, len(candidates), Path(numbered.png_file).read_bytes(), provider, variant)
    seconds = float(np.sum(answer.durations_s))
    label = provider.model
    if answer.provider_failed:
        raise TransientFailure("vlm", "vlm_error", f"{label}: {answer.error}")
    if answer.labels is None:
        return ScoredSelection(label, (), float("nan"), float("nan"), float("nan"), f"vlm_error: {answer.error}",
                               seconds)
    return score_labels(scene, candidates, answer.labels, label, friction, seconds, carry)


@task(name="check-grasp-ik", **cached_task_options("ik", VERSIONS["ik"]))
def check_ik(store: ArtifactStore, scene_path: str, perception_path: str, candidates_path: str, scored_path: str,
             robot: RobotSpecConfig, grasping: GraspOptions, planning: PlanningOptions, sim: SimOptions) -> str:
    """Whether the scored selection's grasp set is IK-feasible for the N robots (Table II's success)."""
    scene, perception = load(scene_path, Scene), load(perception_path, Perception)
    candidates, scored = load(candidates_path, list[Candidate]), load(scored_path, ScoredSelection)
    return store.pass_failure("ik", scene, perception, candidates, scored) or store.run(
        "ik", lambda: check_grasp_ik(scene.value, perception.value, candidates.value, scored.value.labels, robot,
                                     grasping, planning, sim) if scored.value.labels else IKCheck(False, "no selection",
                                                                                                  0.0))


@task(name="check-candidates", **cached_task_options("candidate_check", VERSIONS["candidate_check"]),
      task_run_name="check-candidates-{source}")
def check_scene_candidates(store: ArtifactStore, scene_path: str, candidates_path: str, source: str,
                           requested: int) -> str:
    """How many of the scene's candidates from ``source`` hold its true mesh (``CandidateCheck``)."""
    scene, candidates = load(scene_path, Scene), load(candidates_path, list[Candidate])
    return store.pass_failure("candidate_check", scene, candidates) or store.run(
        "candidate_check", lambda: check_candidates(
            scene.value.object.mesh(), np.array([c.grasp.T_o_g for c in candidates.value]).reshape(-1, 4, 4),
            source, requested, AnnotationOptions()))
