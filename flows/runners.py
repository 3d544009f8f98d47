"""The task runner of a flow, chosen by config (``RunnerOptions``), so that a lab can send the same
flows to a cluster without code changes.

Dask and Ray are imported only when a config asks for them: a sequential run needs neither, and
Ray is an optional extra (``pip install -e '.[ray]'``).
"""

from __future__ import annotations

import importlib
import os
from pathlib import Path
from typing import Any, TypeVar

from prefect import Flow
from prefect.task_runners import ProcessPoolTaskRunner, TaskRunner, ThreadPoolTaskRunner

from collabot.errors import ConfigError
from collabot.experiment_options import RunnerOptions
from collabot.store import ArtifactStore

R = TypeVar("R")
INSTALL = {"dask": "prefect-dask and dask[distributed] (dependencies of collabot: pip install -e .)",
           "ray": "prefect-ray and ray (the ray extra: pip install -e '.[ray]')"}


def task_runner_for(options: RunnerOptions) -> TaskRunner:
    """A new Prefect task runner for ``options.kind``.

    ``sequential`` flows call their tasks in order and submit nothing, so one thread is enough
    for anything submitted anyway. A dask LocalCluster runs one task per worker process: the
    episodes are CPU-bound Python (physics, planning) and would share the GIL in threads.
    """
    if options.kind in ("sequential", "threads"):
        return ThreadPoolTaskRunner(max_workers=1 if options.kind == "sequential" else options.workers)
    if options.kind == "processes":
        return ProcessPoolTaskRunner(max_workers=options.workers)
    if options.kind == "dask":
        runner = _runner_class("dask", "prefect_dask", "DaskTaskRunner")
        if options.address:
            return runner(address=options.address)
        return runner(cluster_class="distributed.LocalCluster",
                      cluster_kwargs={"n_workers": options.workers, "threads_per_worker": 1, "processes": True})
    return _runner_class("ray", "prefect_ray", "RayTaskRunner")(address=options.address)


def artifact_store(options: RunnerOptions | None = None) -> ArtifactStore:
    """The artifact store of a run: ``<storage_path>/artifacts`` when the runner names shared storage,
    else ``COLLABOT_ARTIFACTS`` or ``<COLLABOT_STATE>/artifacts`` (default ``.state/artifacts``).

    Built once by the flow and passed to every task it runs, so workers in other processes (or on
    other machines) write where the flow reads; the environment is read here, never set.
    """
    if options is not None and options.storage_path is not None:
        return ArtifactStore(options.storage_path / "artifacts")
    state = Path(os.environ.get("COLLABOT_STATE", ".state"))
    return ArtifactStore(Path(os.environ.get("COLLABOT_ARTIFACTS", state / "artifacts")))


def run_flow(flow: Flow[..., R], options: RunnerOptions, *args: Any) -> R:
    """Call ``flow`` on the task runner ``options`` asks for.

    With ``storage_path`` the flow keeps Prefect's results (the cache records) in
    ``<folder>/results``, which Prefect passes to every worker with the flow's context; the flow's
    artifact store is ``<folder>/artifacts`` (``artifact_store``).
    """
    settings: dict[str, Any] = {"task_runner": task_runner_for(options)}
    if options.storage_path is not None:
        settings["result_storage"] = options.storage_path / "results"  # a Path: a local-file-system storage
    return flow.with_options(**settings)(*args)


def _runner_class(kind: str, module: str, name: str) -> type[TaskRunner]:
    try:
        return getattr(importlib.import_module(module), name)
    except ImportError:
        raise ConfigError(f"kind {kind} needs {INSTALL[kind]}", field="runner.kind") from None
