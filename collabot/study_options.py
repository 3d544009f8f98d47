"""The root config of a study: one base experiment and named variants of it (``--set`` overrides).

An ablation, a robustness study and a team-size study differ only in how their rows are read
(``collabot.report.study``); ``collabot.config.load_study`` builds every variant's experiment.
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import Field, model_validator

from collabot.experiment_options import ExperimentConfig
from collabot.options import FieldError, StrictModel

STUDY_KINDS = ("ablation", "robustness", "scaling")  # also the paper config's optional study sections


class StudyVariant(StrictModel):
    """One row of a study: the base experiment changed by ``overrides`` (``--set`` syntax).

    ``factor`` and ``level`` place it on a robustness curve (``friction`` at 0.5) or a team-size
    axis (``robots`` at 4); an ablation leaves them unset. ``experiment`` is filled when the study
    is loaded: the base with the overrides applied, validated like any experiment.
    """

    name: str
    overrides: list[str] = Field(default_factory=list)
    factor: str = ""
    level: float | None = None
    experiment: ExperimentConfig | None = None


class StudyConfig(StrictModel):
    """Root config of a study over one base experiment (``kind: ablation``, ``robustness`` or ``scaling``).

    Every variant runs the base's episodes: the same seed, so the same object instances and robot
    placements wherever its overrides leave the task alone, and every stage its overrides do not
    touch is a cache hit on the base's. An ablation or a robustness study must keep the base's
    tasks and episode counts (its rows are compared episode by episode, McNemar's test); a scaling
    study changes the tasks (team size, object size) and keeps the seed. ``base_name`` names the
    base's own row; ``nominal`` gives, per factor, the level the base stands at on its curve.
    """

    kind: Literal["ablation", "robustness", "scaling"]
    name: str
    experiment: ExperimentConfig
    base_name: str = "base"
    variants: list[StudyVariant]
    nominal: dict[str, float] = Field(default_factory=dict)
    report_dir: str = Field(default="", description="defaults to reports/<name>")

    @model_validator(mode="after")
    def _same_episodes(self) -> StudyConfig:
        names = [self.base_name, *(v.name for v in self.variants)]
        if len(set(names)) != len(names):
            raise FieldError("variants", f"variant names must differ from each other and base_name: {names}")
        base = self.experiment
        for k, variant in enumerate(self.variants):
            run = variant.experiment
            if run is None:
                raise FieldError(f"variants.{k}", "was not resolved against the experiment")
            if run.seed != base.seed:
                raise FieldError(f"variants.{k}.overrides", "must keep the experiment's seed (the same episodes)")
            if self.kind == "scaling":
                continue
            shape = [(t.task.name, t.episodes, t.instances) for t in run.tasks]
            if shape != [(t.task.name, t.episodes, t.instances) for t in base.tasks]:
                raise FieldError(f"variants.{k}.overrides",
                                 f"an {self.kind} variant must keep the experiment's tasks, episode and instance "
                                 "counts (its episodes are compared one by one with the base's)")
        return self

    @property
    def report_path(self) -> Path:
        return Path(self.report_dir or f"reports/{self.name}")

    def runs(self) -> list[tuple[str, ExperimentConfig]]:
        """The base and every variant: (row name, its experiment named after the row, its episode
        report in ``runs/<row>/`` of the study's folder), base first."""
        rows = [(self.base_name, self.experiment), *((v.name, v.experiment) for v in self.variants)]
        return [(name, run.model_copy(update={"name": f"{self.name}-{slug(name)}",
                                              "report_dir": str(self.report_path / "runs" / slug(name))}))
                for name, run in rows]


def slug(text: str) -> str:
    """A file-name form of a row name: lowercase letters, digits and dashes."""
    return "-".join("".join(ch if ch.isalnum() else " " for ch in text.lower()).split()) or "variant"
