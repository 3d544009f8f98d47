"""``collabot run configs/experiments/table2.yaml``: Table II, the grasp-selection prompt ablation.

The same table is seen from several robot cameras (one scene entry per placement). Each view's
numbered candidates go to every provider with every prompt variant (or, with no provider, to the
model-free selectors); each answer is scored and its grasp set checked for multi-robot IK.
"""

from __future__ import annotations

from dataclasses import dataclass

from prefect import flow, get_run_logger

from collabot.config import PromptAblationConfig
from collabot.grasping.scoring import ScoredSelection
from collabot.pipeline.ik_check import IKCheck
from collabot.provenance import write_provenance
from collabot.report.html import write_html_report
from collabot.report.prompt_ablation import ViewOutcome, write_table2
from collabot.store import load
from flows.grasp_selection import copy_numbered_image, load_providers, scene_candidates, slug, unasked_selection
from flows.progress import Tracker, all_cached
from flows.runners import artifact_store
from flows.states import StateCounter
from tasks.grasp_selection import ask_vlm, check_ik, score_selector


@dataclass(frozen=True)
class PromptAblationOutcome:
    """Every view's outcomes, the files written and how many task runs were computed."""

    outcomes: list[ViewOutcome]
    report_files: list[str]
    task_states: dict[str, int]

    @property
    def computed(self) -> int:
        return self.task_states.get("Completed", 0)


@flow(name="prompt-ablation", flow_run_name="prompt-ablation-{config.name}", log_prints=True)
def prompt_ablation_flow(config: PromptAblationConfig) -> PromptAblationOutcome:
    """Every view × provider × variant (or view × selector), scored and IK-checked; writes ``table2.md``."""
    logger = get_run_logger()
    providers = load_providers(config.providers)
    store = artifact_store()
    stages, call = config.stages, StateCounter(store)
    outcomes = []
    tracker = Tracker(f"{config.name} views", len(config.views), "views")
    for entry in config.views:
        before = call.states.copy()
        paths = scene_candidates(store, call, entry, stages)
        scene, perception, candidates = paths["scene"], paths["perception"], paths["candidates"]
        copy_numbered_image(paths["numbered"], config.report_path / "images" / f"{slug(entry.label)}.png")
        friction, carry = stages.selection.friction, stages.selection.carry
        asked = [(p.model, v, call(ask_vlm, store, scene, candidates, paths["numbered"], p, v, friction, carry))
                 for p in providers for v in config.variants]
        if not providers:
            asked = [(name, name, call(score_selector, store, scene, perception, candidates, name, friction, carry))
                     for name in config.selectors]
        for answerer, variant, scored_path in asked:
            scored = load(scored_path, ScoredSelection)
            if scored.failure is not None:
                logger.warning("%s: %s", entry.label, scored.failure.reason)
                if scored.failure.category == "vlm_error":  # a VLM not asked this run: a failed row, not none
                    outcomes.append(ViewOutcome(entry.label, answerer, variant,
                                                unasked_selection(answerer, scored.failure.reason),
                                                IKCheck(False, "no grasp set to check", 0.0)))
                continue
            ik = load(call(check_ik, store, scene, perception, candidates, scored_path, entry.task.robot,
                           stages.grasping, stages.planning, stages.sim), IKCheck)
            check = ik.value if ik.failure is None else IKCheck(False, ik.failure.reason, 0.0)
            outcomes.append(ViewOutcome(entry.label, answerer, variant, scored.value, check))
            logger.info("%s %s %s: f_max %.4g, IK %s", entry.label, answerer, variant, scored.value.f_max,
                        check.feasible)
        tracker.tick(all_cached(call.states - before), entry.label)
    files = write_table2(outcomes, config.report_path, config.name, vlm_used=bool(providers))
    files.append(write_provenance(config.report_path, {"prompt_ablation": config}))
    files.append(write_html_report(config.report_path))
    logger.info("task runs: %s", dict(call.states))
    return PromptAblationOutcome(outcomes, [str(f) for f in files], dict(call.states))
