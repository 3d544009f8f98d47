"""``collabot run configs/datasets/<name>.yaml``: objects → DA² grasp files → local samples → shards.

Every object's build, grasp annotation and views are three cached tasks, submitted to the task
runner so that objects run in parallel; changing one family's parameters changes only that family's object
records, so only their annotations and views are recomputed.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from pathlib import Path

from prefect import flow, get_run_logger
from prefect.artifacts import create_progress_artifact, update_progress_artifact
from prefect.futures import as_completed
from prefect.task_runners import ProcessPoolTaskRunner, ThreadPoolTaskRunner

from collabot.artifacts import file_digest
from collabot.config import DatasetConfig
from collabot.data.shards import read_manifest
from collabot.objects import family_ranges
from collabot.objects.shapenet import find_meshes
from collabot.store import ArtifactStore
from flows.progress import CACHED, Tracker
from flows.runners import artifact_store
from tasks.dataset import annotate_object, assemble_dataset, import_mesh, make_object, sample_object_views


@dataclass(frozen=True)
class DatasetOutcome:
    """The manifest written and how many task runs were computed versus read from the cache."""

    manifest: str
    counts: dict[str, int]
    task_states: dict[str, int]

    @property
    def computed(self) -> int:
        return self.task_states.get("Completed", 0)


def _object_futures(config: DatasetConfig, store: ArtifactStore) -> list:
    futures = []
    for family, entry in sorted(config.objects.families.items()):
        family_ranges(family, entry.ranges)  # unknown family or parameter: a ConfigError before any work
        futures += [make_object.submit(store, family, index, dict(entry.ranges), config.seed)
                    for index in range(entry.count)]
    if config.objects.shapenet is not None:
        sources = find_meshes(Path(config.objects.shapenet.root))[: config.objects.shapenet.limit]
        futures += [import_mesh.submit(store, str(source.path), source.id, source.category,
                                       file_digest(source.path), index, config.seed)
                    for index, source in enumerate(sources)]
    return futures


@flow(name="dataset", flow_run_name="dataset-{config.name}", log_prints=True,
      task_runner=ThreadPoolTaskRunner(max_workers=2))
def build_dataset(config: DatasetConfig) -> DatasetOutcome:
    """Generate (or load from the cache) every part of the dataset and assemble it."""
    logger = get_run_logger()
    store = artifact_store()
    objects = _object_futures(config, store)
    grasps = [annotate_object.submit(store, obj, config.annotation, config.seed) for obj in objects]
    views = [sample_object_views.submit(store, obj, grasp, config.samples.views_per_object, config.samples,
                                        config.seed) for obj, grasp in zip(objects, grasps, strict=True)]
    every = objects + grasps + views
    progress = create_progress_artifact(0.0, key=f"dataset-{config.name.lower().replace('_', '-')}",
                                        description=f"dataset {config.name}: object and view tasks done")
    tracker = Tracker(f"dataset {config.name}", len(every), "object and view task runs")
    for done, future in enumerate(as_completed(every), start=1):
        tracker.tick(future.state.name == CACHED)
        if done % max(1, len(every) // 20) == 0 or done == len(every):
            update_progress_artifact(progress, 100.0 * done / len(every))
            logger.info("%d / %d object and view tasks done", done, len(every))
    manifest_task = assemble_dataset
    if not (config.output_path / "manifest.json").is_file():
        manifest_task = assemble_dataset.with_options(refresh_cache=True)  # the folder was removed: rewrite it
    manifest = manifest_task.submit(store, [f.result() for f in objects], [f.result() for f in grasps],
                                    [f.result() for f in views], config)
    manifest_path = manifest.result()
    states = Counter(future.state.name for future in [*every, manifest])
    counts = read_manifest(config.output_path)["counts"]
    logger.info("dataset %s: %s", config.name, counts)
    return DatasetOutcome(manifest_path, counts, dict(states))


def run_dataset(config: DatasetConfig) -> DatasetOutcome:
    """``build_dataset`` on the task runner the config asks for (threads or processes)."""
    runners = {"threads": ThreadPoolTaskRunner, "processes": ProcessPoolTaskRunner}
    return build_dataset.with_options(task_runner=runners[config.task_runner](max_workers=config.max_workers))(config)
