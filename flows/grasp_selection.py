"""``collabot run configs/experiments/table1.yaml``: Table I, grasp selection across selectors and VLMs.

Each scene (a task at a fixed seed) goes through the episode pipeline's cached scene,
perception and candidate tasks once; every model-free selector and every configured VLM then
chooses N of the same K numbered candidates, and the chosen set is scored with the true mass and
centre of mass. Nothing is planned or simulated: Table I judges the choice alone.
"""

from __future__ import annotations

import math
import shutil
from dataclasses import dataclass
from pathlib import Path

from prefect import flow, get_run_logger

from collabot.artifacts import atomic_path
from collabot.config import GraspSelectionConfig, SceneEntry
from collabot.errors import ConfigError
from collabot.grasping.numbered_image import NumberedCandidates
from collabot.grasping.scoring import ScoredSelection
from collabot.grasping.validity import CandidateCheck
from collabot.pipeline import episode_parameters, walk
from collabot.pipeline.options import StageOptions
from collabot.provenance import write_provenance
from collabot.report.grasp_selection import SceneSelections, optimal_violations, write_table1
from collabot.report.html import write_html_report
from collabot.scene import Scene
from collabot.store import ArtifactStore, load
from collabot.vlm.providers import ProviderConfig, load_provider_config, provider_from_config
from flows.experiment import cached_stages
from flows.progress import Tracker, all_cached
from flows.runners import artifact_store
from flows.states import StateCounter
from tasks.grasp_selection import ask_vlm, check_scene_candidates, score_selector


@dataclass(frozen=True)
class GraspSelectionOutcome:
    """Per-scene selections, the files written, how many task runs were computed, and check failures."""

    scenes: list[SceneSelections]
    report_files: list[str]
    task_states: dict[str, int]
    violations: list[str]

    @property
    def computed(self) -> int:
        return self.task_states.get("Completed", 0)


def load_providers(names: list[str]) -> list[ProviderConfig]:
    """The provider configs of the files ``names``; each must be usable now (SDK present, key set),
    so a missing key stops the run before anything is computed."""
    providers = []
    for name in names:
        provider = load_provider_config(Path(name))
        provider_from_config(provider)  # raises ConfigError naming the missing key variable
        providers.append(provider)
    return providers


SCENE_STAGES = ("scene", "perception", "candidates", "numbered")
"""The pipeline's stages a selection table needs: a scene's numbered candidates, nothing planned."""


def scene_candidates(store: ArtifactStore, call: StateCounter, entry: SceneEntry,
                     stages: StageOptions) -> dict[str, str]:
    """The cached scene, perception, candidate and numbered-image artifacts of one scene entry."""
    parameters = episode_parameters(entry.task, stages, entry.seed, None)
    return walk(SCENE_STAGES, parameters, cached_stages(store, call))


def checked_candidates(store: ArtifactStore, call: StateCounter, entry: SceneEntry,
                       config: GraspSelectionConfig) -> tuple[CandidateCheck, ...]:
    """Each of ``config.candidate_sources``' K candidates of the scene, checked on the true mesh."""
    checks = []
    for source in config.candidate_sources:
        stages = config.stages.model_copy(update={
            "grasping": config.stages.grasping.model_copy(update={"source": source})})
        paths = walk(("scene", "perception", "candidates"), episode_parameters(entry.task, stages, entry.seed, None),
                     cached_stages(store, call))
        checked = load(call(check_scene_candidates, store, paths["scene"], paths["candidates"], source,
                            entry.task.num_candidates), CandidateCheck)
        checks.append(checked.value if checked.failure is None else
                      CandidateCheck(source, entry.task.num_candidates, 0, {},
                                     f"{checked.failure.category}: {checked.failure.reason}"))
    return tuple(checks)


def copy_numbered_image(numbered: str, target: Path) -> None:
    """Put the numbered candidate image (if the run had cameras) beside the report."""
    image = load(numbered, NumberedCandidates | None).value
    if image is not None:
        with atomic_path(target) as path:
            shutil.copyfile(image.png_file, path)


def _scene_selections(store: ArtifactStore, call: StateCounter, entry: SceneEntry, config: GraspSelectionConfig,
                      providers: list[ProviderConfig], images: Path) -> SceneSelections:
    stages, friction, carry = config.stages, config.stages.selection.friction, config.stages.selection.carry
    paths = scene_candidates(store, call, entry, stages)
    scored = [call(score_selector, store, paths["scene"], paths["perception"], paths["candidates"], name, friction,
                   carry) for name in config.selectors]
    asked = [call(ask_vlm, store, paths["scene"], paths["candidates"], paths["numbered"], provider,
                  config.prompt_variant, friction, carry) for provider in providers]
    scene = load(paths["scene"], Scene).value
    results = [load(path, ScoredSelection) for path in scored]
    answers = [(provider.model, load(path, ScoredSelection)) for provider, path in zip(providers, asked, strict=True)]
    rows = [r.value for r in results if r.failure is None]
    for model, r in answers:  # a VLM that could not be asked this run is its own row; nothing else fails here
        if r.failure is None or r.failure.category == "vlm_error":
            rows.append(r.value if r.failure is None else unasked_selection(model, r.failure.reason))
    failure = next((r.failure for r in results + [r for _, r in answers]
                    if r.failure is not None and r.failure.category != "vlm_error"), None)
    copy_numbered_image(paths["numbered"], images / f"{slug(entry.label)}.png")
    return SceneSelections(
        entry.label, scene.num_robots, entry.task.num_candidates, scene.object.id, scene.object.mass,
        tuple(rows), failure=f"{failure.category}: {failure.reason}" if failure else "",
        candidate_checks=checked_candidates(store, call, entry, config))


def unasked_selection(model: str, reason: str) -> ScoredSelection:
    """The row of a VLM whose provider failed this run (its stage raised ``TransientFailure``): in the
    tables as ``vlm_error``, with the reason, and asked again by the next run."""
    return ScoredSelection(model, (), math.nan, math.nan, math.nan, f"vlm_error: {reason} (not cached)", 0.0)


def slug(label: str) -> str:
    """A file name for a table label ("Tilted TABLE" → "tilted_table")."""
    return "".join(ch.lower() if ch.isalnum() else "_" for ch in label).strip("_")


@flow(name="grasp-selection", flow_run_name="grasp-selection-{config.name}", log_prints=True)
def grasp_selection_flow(config: GraspSelectionConfig) -> GraspSelectionOutcome:
    """Every scene × selector (and VLM), scored; writes ``table1.md``, ``selections.csv`` and the images."""
    logger = get_run_logger()
    if not config.scenes:
        raise ConfigError("at least one scene is needed", field="scenes")
    providers = load_providers(config.providers)
    store = artifact_store()
    call, scenes = StateCounter(store), []
    tracker = Tracker(f"{config.name} scenes", len(config.scenes), "scenes")
    for entry in config.scenes:
        before = call.states.copy()
        scenes.append(_scene_selections(store, call, entry, config, providers, config.report_path / "images"))
        tracker.tick(all_cached(call.states - before), entry.label)
    for scene in scenes:
        for s in scene.selections:
            logger.info("%s %s: labels %s, f_max %.4g (%s)", scene.label, s.selector, s.labels, s.f_max, s.status)
    files = write_table1(scenes, config.report_path, config.name, vlm_used=bool(providers))
    files.append(write_provenance(config.report_path, {"grasp_selection": config}))
    files.append(write_html_report(config.report_path))
    violations = optimal_violations(scenes)
    for problem in violations:
        logger.error("check failed: %s", problem)
    logger.info("task runs: %s", dict(call.states))
    return GraspSelectionOutcome(scenes, [str(f) for f in files], dict(call.states), violations)
