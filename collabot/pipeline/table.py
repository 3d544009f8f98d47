"""The episode pipeline as data: one table of stages, each with its declared inputs and output.

Everything that runs an episode is made from this table: the cached Prefect tasks (``tasks/``,
keyed on the declared inputs' digests and the stage version), the flows (which compose stages by
name) and the in-process runner behind ``collabot episode`` (``collabot.pipeline.walk``). Adding a
stage is one ``Stage`` entry here plus its function.

An input's source is either an earlier stage's name (its artifact, decoded as that stage's
``output``) or a run parameter: ``task``, ``stages``, ``seed``, ``object_seed``, ``episode``,
``provider``, ``checkpoint``, ``video``, ``folder``, or a field of one (``task.robot``,
``stages.sim``). A stage whose artifact input holds a failure stores that failure again without
running, unless it takes ``failures`` (the result row and the visuals report on failed episodes).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

from collabot.grasping import Candidate, Selection
from collabot.grasping.numbered_image import NumberedCandidates
from collabot.grasping.options import GraspOptions, RefinementOptions, SelectionOptions
from collabot.pipeline.options import StageOptions
from collabot.pipeline.recovery import Recovery
from collabot.pipeline.steps import (
    BlobWriter,
    GraspSet,
    Perception,
    PlannedMotion,
    SetRefiner,
    choose_grasps,
    number_candidates,
    perceive,
    plan,
    propose_candidates,
    recovery_for,
    refine_sets,
    refined_set,
    simulate,
)
from collabot.pipeline.summary import summarize
from collabot.pipeline.visuals import write_episode_visuals
from collabot.planning.options import PlanningOptions
from collabot.result import EpisodeResult
from collabot.robots.options import RobotSpecConfig
from collabot.scene import Scene, sample_scene
from collabot.scene.options import TaskConfig
from collabot.sim.options import ComplianceOptions, PerturbationOptions, RecoveryOptions, SimOptions
from collabot.sim.rollout import RolloutRecord
from collabot.store import Loaded
from collabot.vlm.providers import ProviderConfig


@dataclass(frozen=True)
class Stage:
    """One step of the pipeline.

    Attributes:
        name: the stage's artifact folder, its cache-key name and the key other stages name it by.
        task_name: the name of its Prefect task.
        fn: the stage function, called with one keyword argument per input.
        inputs: the function's parameter → the source of its value (a stage name or a run parameter).
        output: the type its artifact decodes into.
        version: bumped when the function's output changes for the same inputs (a new cache key).
        images: folder of the PNG files it writes besides its artifact; the function gets a
            ``store_image`` writer for them, so no stage writes a file the table does not name.
        failures: the function takes its artifact inputs as ``Loaded`` (value or failure) and runs
            even when an upstream stage failed.
    """

    name: str
    task_name: str
    fn: Callable[..., Any]
    inputs: Mapping[str, str]
    output: Any
    version: str
    images: str = ""
    failures: bool = False


def _scene(task: TaskConfig, seed: int, object_seed: int | None) -> Scene:
    """The object (from ``object_seed`` when episodes share instances), its goal and the robots' start."""
    return sample_scene(task, seed, object_seed)


def _candidates(scene: Scene, perception: Perception, options: GraspOptions, count: int,
                checkpoint: str) -> list[Candidate]:
    """K numbered candidates (``checkpoint``, the LoGNet checkpoint's digest when one is used, is an
    input so that a model retrained at the same path misses the cache)."""
    return propose_candidates(scene, perception.cloud, options, count, perception.cameras)


def _selection(scene: Scene, perception: Perception, candidates: list[Candidate], numbered: NumberedCandidates | None,
               robot: RobotSpecConfig, options: SelectionOptions, provider: ProviderConfig | None) -> Selection:
    """N of the K candidates, by the configured selector or by the VLM ``provider`` (whose config, not
    only its file name, is part of the cache key; its key never is); the robot's base stand-off
    says where the bases will stand."""
    return choose_grasps(scene, perception.center_of_mass_o, candidates, options, numbered, provider,
                         robot.base_standoff_m)


def _refine(scene: Scene, perception: Perception, candidates: list[Candidate], selection: Selection,
            options: GraspOptions, refinement: RefinementOptions) -> list[GraspSet]:
    """The selection's grasps and its next-best sets', slid along their edges to balance the object
    (unless ``refinement`` is switched off)."""
    return refine_sets(scene, perception.cloud, perception.center_of_mass_o, candidates, selection, options,
                       refinement.enabled)


def _refiner(scene: Scene, perception: Perception, candidates: list[Candidate], grasping: GraspOptions,
             refinement: RefinementOptions) -> SetRefiner:
    """Refines a next-best grasp set as the refine stage does, when the planner reaches it (each
    set once: a recovery's replan reaches the sets the first plan refined)."""

    @cache
    def refiner(labels: tuple[int, ...]) -> GraspSet:
        return refined_set(scene, perception.cloud, perception.center_of_mass_o, candidates, labels, grasping,
                           refinement.enabled)

    return refiner


def _motion(scene: Scene, perception: Perception, candidates: list[Candidate], grasp_sets: list[GraspSet],
            robot: RobotSpecConfig, planning: PlanningOptions, sim: SimOptions, selection: SelectionOptions,
            grasping: GraspOptions, refinement: RefinementOptions) -> PlannedMotion:
    """IK and both planning stages for the first grasp set that plans, trying at most
    ``selection.grasp_sets``; the next-best sets are refined (as the refine stage does) when reached."""
    return plan(scene, grasp_sets, robot, planning, sim, selection.grasp_sets,
                _refiner(scene, perception, candidates, grasping, refinement))


def _recovery(scene: Scene, perception: Perception, candidates: list[Candidate], grasp_sets: list[GraspSet],
              robot: RobotSpecConfig, options: RecoveryOptions, planning: PlanningOptions, sim: SimOptions,
              selection: SelectionOptions, grasping: GraspOptions, refinement: RefinementOptions) -> Recovery:
    """The episode's slip recovery: it plans again as the motion stage does."""
    return recovery_for(grasp_sets, _refiner(scene, perception, candidates, grasping, refinement), robot, planning,
                        sim, options, selection.grasp_sets)


def _result(task: TaskConfig, stages: StageOptions, episode: int, scene: Loaded, perception: Loaded,
            candidates: Loaded, numbered: Loaded, selection: Loaded, refine: Loaded, motion: Loaded,
            rollout: Loaded) -> EpisodeResult:
    """The EpisodeResult row, with the failure category of the first stage that failed.

    ``stages`` enters the key whole, but every stage before this one is already cached, so a change
    of a success tolerance recomputes only this cheap step.
    """
    loaded = {"perception": perception, "candidates": candidates, "selection": selection, "refine": refine,
              "motion": motion, "rollout": rollout}
    timings = {"scene": scene.seconds}
    timings.update({stage: item.seconds for stage, item in loaded.items() if item.failure is None})
    timings.pop("motion", None)
    failure = next((item.failure for item in loaded.values() if item.failure is not None), None)
    sets = refine.value
    return summarize(
        scene.value, task, stages, episode, timings, motion=motion.value, record=rollout.value, failure=failure,
        num_candidates=len(candidates.value) if candidates.value else 0,
        selected_labels=" ".join(map(str, selection.value.labels)) if selection.value else "",
        perception=perception.value, grasps=list(sets[0].grasps) if sets else None,
        numbered_image=numbered.value.png_file if numbered.value else "",
    )


def _visuals(task: TaskConfig, stages: StageOptions, folder: str, scene: Loaded, perception: Loaded, motion: Loaded,
             candidates: Loaded, refine: Loaded, numbered: Loaded, result: Loaded) -> list[str]:
    """The episode's video and image sheet under ``folder`` (named ``<task>-<episode>``)."""
    row: EpisodeResult = result.value
    verdict = "success" if row.success else f"{row.failure_category}: {row.failure_reason}"
    chosen = [int(label) for label in row.selected_labels.split()]
    image = Path(numbered.value.png_file) if numbered.value else None
    recovery = None
    if motion.value is not None:  # the replay recovers as the rollout did
        recovery = _recovery(scene.value, perception.value, candidates.value, refine.value, task.robot,
                             stages.recovery, stages.planning, stages.sim, stages.selection, stages.grasping,
                             stages.refinement)
    return [str(f) for f in write_episode_visuals(
        scene.value, motion.value, task.robot, stages, candidates.value or [], chosen, image, verdict,
        Path(folder), f"{task.name}-{row.episode}", recovery)]


def _rollout(scene: Scene, perception: Perception, candidates: list[Candidate], grasp_sets: list[GraspSet],
             motion: PlannedMotion, robot: RobotSpecConfig, sim: SimOptions, perturbation: PerturbationOptions,
             compliance: ComplianceOptions, recovery: RecoveryOptions, planning: PlanningOptions,
             selection: SelectionOptions, grasping: GraspOptions, refinement: RefinementOptions,
             video: str | None) -> RolloutRecord:
    """robosuite physics rollout of the plan (recording a video when ``video`` names a file), on
    the object as ``perturbation`` changes it, with the compliant layer as ``compliance`` says
    (their own parts of the key: no earlier stage reads them) and the slip recovery as
    ``recovery`` says (it plans again with the motion stage's inputs)."""
    return simulate(scene, motion, robot, sim, Path(video) if video else None, perturbation=perturbation,
                    compliance=compliance, recovery=_recovery(scene, perception, candidates, grasp_sets, robot,
                                                              recovery, planning, sim, selection, grasping, refinement))


def _numbered(scene: Scene, perception: Perception, candidates: list[Candidate],
              store_image: BlobWriter) -> NumberedCandidates | None:
    """The candidates' labels drawn on the camera image they belong to (s_i), for the VLM and the report."""
    return number_candidates(scene, perception, candidates, store_image)


STAGES: tuple[Stage, ...] = (
    Stage("scene", "build-scene", _scene, {"task": "task", "seed": "seed", "object_seed": "object_seed"}, Scene, "4"),
    Stage("perception", "perceive-object", perceive,
          {"scene": "scene", "obj": "task.object", "start": "task.start", "robot": "task.robot",
           "options": "stages.perception", "sim": "stages.sim"}, Perception, "12", images="views"),
    Stage("candidates", "generate-grasp-candidates", _candidates,
          {"scene": "scene", "perception": "perception", "options": "stages.grasping", "count": "task.num_candidates",
           "checkpoint": "checkpoint"}, list[Candidate], "7"),
    Stage("numbered", "number-candidates", _numbered,
          {"scene": "scene", "perception": "perception", "candidates": "candidates"},
          NumberedCandidates | None, "1", images="numbered"),
    Stage("selection", "select-grasps", _selection,
          {"scene": "scene", "perception": "perception", "candidates": "candidates", "numbered": "numbered",
           "robot": "task.robot", "options": "stages.selection", "provider": "provider"}, Selection, "11"),
    Stage("refine", "refine-grasps", _refine,
          {"scene": "scene", "perception": "perception", "candidates": "candidates", "selection": "selection",
           "options": "stages.grasping", "refinement": "stages.refinement"}, list[GraspSet], "8"),
    Stage("motion", "plan-motion", _motion,
          {"scene": "scene", "perception": "perception", "candidates": "candidates", "grasp_sets": "refine",
           "robot": "task.robot", "planning": "stages.planning", "sim": "stages.sim",
           "selection": "stages.selection", "grasping": "stages.grasping", "refinement": "stages.refinement"},
          PlannedMotion, "15"),
    Stage("rollout", "rollout-episode", _rollout,
          {"scene": "scene", "perception": "perception", "candidates": "candidates", "grasp_sets": "refine",
           "motion": "motion", "robot": "task.robot", "sim": "stages.sim", "perturbation": "stages.perturbation",
           "compliance": "stages.compliance", "recovery": "stages.recovery", "planning": "stages.planning",
           "selection": "stages.selection", "grasping": "stages.grasping", "refinement": "stages.refinement",
           "video": "video"}, RolloutRecord, "9"),
    Stage("result", "summarize-episode", _result,
          {"task": "task", "stages": "stages", "episode": "episode", "scene": "scene", "perception": "perception",
           "candidates": "candidates", "numbered": "numbered", "selection": "selection", "refine": "refine",
           "motion": "motion", "rollout": "rollout"}, EpisodeResult, "9", failures=True),
    Stage("visuals", "record-visuals", _visuals,
          {"task": "task", "stages": "stages", "folder": "folder", "scene": "scene", "perception": "perception",
           "motion": "motion", "candidates": "candidates", "refine": "refine", "numbered": "numbered",
           "result": "result"}, list[str], "4", failures=True),
)
STAGE = {stage.name: stage for stage in STAGES}
EPISODE = ("scene", "perception", "candidates", "numbered", "selection", "refine", "motion", "rollout", "result")
"""The stages of one episode, scene to result row (the visuals are asked for separately)."""
