"""One task per episode stage (DESIGN.md section 4), each cached on its config and input artifacts."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from prefect import task

from collabot import episode
from collabot.config import (
    GraspOptions,
    PerceptionOptions,
    PlanningOptions,
    RobotSpecConfig,
    SelectionOptions,
    SimOptions,
    StageOptions,
    TaskConfig,
)
from collabot.grasping import Candidate, GraspPose, Selection
from collabot.grasping.numbered_image import png_bytes, write_numbered_image
from collabot.report.episode_visuals import write_episode_visuals
from collabot.result import EpisodeResult
from collabot.scene import Scene, sample_scene
from collabot.sim.rollout import RolloutRecord
from collabot.vlm.providers import ProviderConfig
from tasks.store import StageCache, load, pass_failure, run_stage, store_root, write_blob

STAGE_VERSIONS = {
    "scene": "3", "perception": "8", "candidates": "4", "selection": "4", "refine": "4", "motion": "10",
    "rollout": "4", "result": "6", "visuals": "2",
}


def _stage_task(stage: str, name: str):
    """Decorator factory: a persisted, cached Prefect task for ``stage``."""
    return task(
        name=name,
        cache_policy=StageCache(stage=stage, version=STAGE_VERSIONS[stage]),
        persist_result=True,
        task_run_name=f"{name}-{{seed}}" if stage == "scene" else name,
    )


@_stage_task("scene", "build-scene")
def build_scene(task_config: TaskConfig, seed: int, object_seed: int | None = None) -> str:
    """Sample the object (from ``object_seed`` when episodes share instances), goal and initial robot poses."""
    return run_stage("scene", lambda: sample_scene(task_config, seed, object_seed))


@_stage_task("perception", "perceive-object")
def perceive_object(scene_path: str, robot: RobotSpecConfig, options: PerceptionOptions, sim: SimOptions) -> str:
    """The object point cloud P_obj (with capture timings and quality figures)."""
    scene = load(scene_path, Scene)
    return pass_failure("perception", scene) or run_stage(
        "perception", lambda: episode.perceive(scene.value, robot, options, sim,
                                               store_image=lambda rgb: write_blob("views", png_bytes(rgb), ".png")))


@_stage_task("candidates", "generate-grasp-candidates")
def generate_grasp_candidates(scene_path: str, cloud_path: str, options: GraspOptions, count: int,
                              checkpoint_digest: str = "") -> str:
    """K numbered grasp candidates.

    ``checkpoint_digest`` (of the LoGNet checkpoint, when one is used) is an input so that a
    retrained model at the same path misses the cache.
    """
    scene, perception = load(scene_path, Scene), load(cloud_path, episode.Perception)
    path = pass_failure("candidates", scene, perception) or run_stage(
        "candidates", lambda: episode.propose_candidates(scene.value, perception.value.cloud, options, count))
    candidates = load(path, list[Candidate])
    if candidates.failure is None:
        numbered = episode.number_candidates(scene.value, perception.value, candidates.value)
        if numbered is not None:
            write_numbered_image(numbered, numbered_image_path(path))
    return path


def numbered_image_path(candidates_path: str) -> Path:
    """Where the numbered image of a candidates artifact lives (named after it, so it shares its cache)."""
    return store_root() / "numbered" / f"{Path(candidates_path).stem}.png"


@_stage_task("selection", "select-grasps")
def select_grasps(scene_path: str, cloud_path: str, candidates_path: str, options: SelectionOptions,
                  provider: ProviderConfig | None = None) -> str:
    """N of the K candidates, chosen by the configured selector or by the VLM ``provider`` (whose
    config, not only its file name, is part of the cache key; its key never is)."""
    scene, perception = load(scene_path, Scene), load(cloud_path, episode.Perception)
    candidates = load(candidates_path, list[Candidate])
    image = numbered_image_path(candidates_path)
    return pass_failure("selection", scene, perception, candidates) or run_stage(
        "selection", lambda: episode.choose_grasps(scene.value, perception.value.center_of_mass_o, candidates.value,
                                                   options, image.read_bytes() if image.is_file() else None,
                                                   provider))


@_stage_task("refine", "refine-grasps")
def refine_grasps(scene_path: str, cloud_path: str, candidates_path: str, selection_path: str,
                  options: GraspOptions) -> str:
    """The selected grasps, slid along their edges to balance the object."""
    scene, perception = load(scene_path, Scene), load(cloud_path, episode.Perception)
    candidates, selection = load(candidates_path, list[Candidate]), load(selection_path, Selection)
    return pass_failure("refine", scene, perception, candidates, selection) or run_stage(
        "refine", lambda: episode.refine(scene.value, perception.value.cloud, perception.value.center_of_mass_o,
                                         candidates.value, selection.value, options))


@_stage_task("motion", "plan-motion")
def plan_motion(scene_path: str, grasps_path: str, selection_path: str, robot: RobotSpecConfig,
                planning: PlanningOptions, sim: SimOptions, cloud_path: str, candidates_path: str,
                grasping: GraspOptions) -> str:
    """Multi-robot IK, stage 1 and stage 2 (falling back on the selection's next-best grasp sets,
    refined from the same cloud and candidates)."""
    scene, grasps, selection = load(scene_path, Scene), load(grasps_path, list[GraspPose]), load(
        selection_path, Selection)
    perception, candidates = load(cloud_path, episode.Perception), load(candidates_path, list[Candidate])

    def refine_labels(labels: tuple[int, ...]) -> list[GraspPose]:
        return episode.refine(scene.value, perception.value.cloud, perception.value.center_of_mass_o,
                              candidates.value, replace(selection.value, labels=labels), grasping)

    return pass_failure("motion", scene, grasps, selection, perception, candidates) or run_stage(
        "motion", lambda: episode.plan(scene.value, grasps.value, selection.value, robot, planning, sim,
                                       refine_labels))


@_stage_task("rollout", "rollout-episode")
def rollout_episode(scene_path: str, motion_path: str, robot: RobotSpecConfig, sim: SimOptions) -> str:
    """robosuite physics rollout of the plan."""
    scene, motion = load(scene_path, Scene), load(motion_path, episode.PlannedMotion)
    return pass_failure("rollout", scene, motion) or run_stage(
        "rollout", lambda: episode.simulate(scene.value, motion.value, robot, sim))


@_stage_task("result", "summarize-episode")
def summarize_episode(task_config: TaskConfig, stages: StageOptions, episode_index: int,
                      paths: dict[str, str]) -> str:
    # ``stages`` enters the key whole, but every stage before this one is already cached, so a
    # change of a success tolerance recomputes only this cheap step.
    """The EpisodeResult row, with the failure category of the first stage that failed."""
    scene_artifact = load(paths["scene"], Scene)
    scene = scene_artifact.value
    loaded = {
        "perception": load(paths["perception"], episode.Perception),
        "candidates": load(paths["candidates"], list[Candidate]),
        "selection": load(paths["selection"], Selection),
        "refine": load(paths["refine"], list[GraspPose]),
        "motion": load(paths["motion"], episode.PlannedMotion),
        "rollout": load(paths["rollout"], RolloutRecord),
    }
    timings = {"scene": scene_artifact.seconds}
    timings.update({stage: item.seconds for stage, item in loaded.items() if item.failure is None})
    timings.pop("motion", None)
    failure = next((item.failure for item in loaded.values() if item.failure is not None), None)
    candidates, selection = loaded["candidates"].value, loaded["selection"].value
    result = episode.summarize(
        scene, task_config, stages, episode_index, timings,
        motion=loaded["motion"].value, record=loaded["rollout"].value, failure=failure,
        num_candidates=len(candidates) if candidates else 0,
        selected_labels=" ".join(map(str, selection.labels)) if selection else "",
        perception=loaded["perception"].value, grasps=loaded["refine"].value,
        numbered_image=str(numbered) if (numbered := numbered_image_path(paths["candidates"])).is_file() else "",
    )
    return run_stage("result", lambda: result)


@_stage_task("visuals", "record-visuals")
def record_visuals(task_config: TaskConfig, stages: StageOptions, paths: dict[str, str], result_path: str,
                   folder: str) -> str:
    """The episode's video and image sheet under ``folder`` (named ``<task>-<episode>``)."""
    scene = load(paths["scene"], Scene).value
    motion = load(paths["motion"], episode.PlannedMotion).value
    candidates = load(paths["candidates"], list[Candidate]).value or []
    result = load_result(result_path)
    verdict = "success" if result.success else f"{result.failure_category}: {result.failure_reason}"
    chosen = [int(label) for label in result.selected_labels.split()]
    numbered = numbered_image_path(paths["candidates"])
    return run_stage("visuals", lambda: [str(f) for f in write_episode_visuals(
        scene, motion, task_config.robot, stages.sim, candidates, chosen, numbered, verdict, Path(folder),
        f"{task_config.name}-{result.episode}")])


def load_result(path: str | Path) -> EpisodeResult:
    """Read a stored EpisodeResult."""
    return load(str(path), EpisodeResult).value
