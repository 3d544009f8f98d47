"""The root config of an episode experiment: its tasks, episode counts, seed, stage options, runner.

``collabot.config`` loads it (resolving task files and ``--set`` overrides); the studies, the
nightly benchmark, the Diffusion Policy baseline and the paper tables all wrap one.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import Field, model_validator

from collabot.options import FieldError, StrictModel
from collabot.pipeline.options import StageOptions
from collabot.scene import experiment_seeds
from collabot.scene.options import TaskConfig


class TaskEntry(StrictModel):
    """One task of an experiment and how many episodes to run on it.

    ``instances``: how many object instances the episodes share (PROTOCOL.md: 10 episodes =
    5 instances × 2 robot placements; episode k uses instance k mod instances); unset, every
    episode draws its own instance.

    ``seeds``: the episodes' scene seeds, one per episode (a result row's ``seed`` reruns its
    scene); unset, episode k's seed derives from the experiment's seed, the task's index and k.
    """

    task: TaskConfig
    episodes: Annotated[int, Field(ge=1)] = 10
    instances: Annotated[int, Field(ge=1)] | None = None
    seeds: Annotated[list[Annotated[int, Field(ge=0, lt=2**32)]], Field(min_length=1)] | None = None

    @model_validator(mode="before")
    @classmethod
    def _seeds_count_the_episodes(cls, data: Any) -> Any:
        if not isinstance(data, dict) or not isinstance(data.get("seeds"), list) or not data["seeds"]:
            return data
        count = len(data["seeds"])
        if "episodes" in data and data["episodes"] != count:
            raise FieldError("episodes", f"{data['episodes']} episodes but {count} seeds: give one or the other, "
                                         "or as many seeds as episodes")
        return {**data, "episodes": count}

    @model_validator(mode="after")
    def _a_seed_per_episode(self) -> TaskEntry:
        if self.seeds is not None and len(set(self.seeds)) != len(self.seeds):
            raise FieldError("seeds", "each episode needs its own seed: the list repeats one")
        return self

    def episode_seeds(self, experiment_seed: int, task_index: int, episode_index: int) -> tuple[int, int | None]:
        """(scene seed, object seed) of episode ``episode_index`` (``collabot.scene.experiment_seeds``,
        the scene seed taken from ``seeds`` when they are listed)."""
        seed, object_seed = experiment_seeds(experiment_seed, task_index, episode_index, self.instances)
        return (self.seeds[episode_index] if self.seeds else seed), object_seed


class RunnerOptions(StrictModel):
    """Where a flow's task runs execute (``flows/runners.py``); results do not depend on it.

    ``sequential`` runs one episode after another in the flow's process (physics and planning
    share few cores); ``threads`` and ``processes`` run ``workers`` episodes at once on this
    machine; ``dask`` sends them to the dask.distributed scheduler at ``address`` (e.g.
    ``tcp://host:8786``) or, with no address, to a ``LocalCluster`` of ``workers`` processes
    started for the run; ``ray`` to the Ray cluster at ``address`` (``ray://host:10001``, ``auto``).

    Every worker must see the same artifact store and Prefect result storage: a worker that cannot
    read an upstream stage's file cannot run the next stage. The flow builds its store once
    (``flows.runners.artifact_store``) and passes it to every task it runs, so a worker writes
    where the flow reads whatever its own environment says. ``result_storage`` names one folder on
    storage that every worker mounts (a path or a ``file://`` URL); the run then keeps its
    artifacts in ``<folder>/artifacts`` and Prefect's results in ``<folder>/results``. Left empty,
    the store is ``COLLABOT_ARTIFACTS`` or ``<COLLABOT_STATE>/artifacts`` as an absolute path,
    which is enough on one machine (a LocalCluster) or where that path is a shared mount. The flow's
    Prefect settings go to the workers with each task, ``PREFECT_API_URL`` included: without one
    (the embedded default) each worker process starts a temporary server of its own, which on a
    remote cluster keeps its task runs in that worker's ``PREFECT_HOME``.
    """

    kind: Literal["sequential", "threads", "processes", "dask", "ray"] = "sequential"
    workers: Annotated[int, Field(ge=1)] | None = None  # threads, processes, dask LocalCluster
    address: str = ""
    result_storage: str = ""

    @model_validator(mode="after")
    def _consistent(self) -> RunnerOptions:
        if self.address and self.kind not in ("dask", "ray"):
            raise ValueError(f"address is for kind dask or ray, not {self.kind}")
        if self.kind == "ray" and not self.address:
            raise ValueError("kind ray needs address: a Ray cluster such as ray://host:10001 or auto")
        if self.workers is not None and (self.kind in ("sequential", "ray") or self.address):
            raise ValueError("workers sizes a local pool (threads, processes, dask without address); "
                             "a running cluster has its own")
        scheme, sep, _ = self.result_storage.partition("://")
        if sep and scheme != "file":
            raise ValueError(f"result_storage {scheme}:// is not supported: the artifact store is a folder, "
                             "give a path or file:// URL on storage every worker mounts")
        return self

    @property
    def storage_path(self) -> Path | None:
        """The shared folder of ``result_storage`` as an absolute path (None when not set)."""
        if not self.result_storage:
            return None
        return Path(self.result_storage.removeprefix("file://")).expanduser().resolve()


class ExperimentConfig(StrictModel):
    """Root config of a `collabot run`: tasks, episode counts, seed, stage options, report folder."""

    name: str
    seed: Annotated[int, Field(ge=0)] = 0
    tasks: list[TaskEntry]
    stages: StageOptions = StageOptions()
    runner: RunnerOptions = RunnerOptions()
    report_dir: str = Field(default="", description="defaults to reports/<name>")
    # ``table3``: the success and failure tables in the paper's layout, beside its numbers
    # ``generalisation``: success by family × team size × obstacle placement (``collabot.report.generalisation``)
    layout: Literal["tasks", "table3", "generalisation"] = "tasks"
    videos: Annotated[int, Field(ge=0)] = 0  # the first this many episodes of each task get a video and image sheet
    failure_visuals: bool = False  # every failed episode gets them too (its failure shown, not only named)

    @property
    def report_path(self) -> Path:
        return Path(self.report_dir or f"reports/{self.name}")
