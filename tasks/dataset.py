"""Dataset tasks: per object, one to build or import it, one to annotate its grasps and one for all
its views' local samples (the mesh loaded and its ray-casting scene built once; a task per view
cost Prefect's per-task overhead ten times per object).

Each task writes its binary output (PLY mesh, DA² h5, npz samples) content-addressed into the
artifact store and returns the path of a small JSON record naming it, so cache keys hash small
files whose content already includes the digests of the big ones.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path

from prefect import task

from collabot.config import DatasetConfig
from collabot.data.annotate import annotate_grasps
from collabot.data.da2 import da2_filename, read_da2, write_da2
from collabot.data.dataset_object import DatasetObject, derived_rng, load_mesh_file, mesh_bytes
from collabot.data.local_samples import random_rotations, sample_view
from collabot.data.options import SampleOptions
from collabot.data.shards import ObjectEntry, write_dataset
from collabot.data.view_file import read_view_samples, view_samples_bytes
from collabot.errors import StageFailure
from collabot.grasping.clearance import raycasting_scene
from collabot.grasping.options import AnnotationOptions
from collabot.objects import sample_family
from collabot.objects.shapenet import InvalidMeshError, load_mesh, normalize_like_da2
from collabot.provenance import code_version, package_versions
from collabot.store import ArtifactStore, load
from tasks.cache import cached_task_options

STAGE_VERSIONS = {"dataset-object": "1", "dataset-grasps": "3", "dataset-views": "1", "dataset": "2"}


@dataclass(frozen=True)
class GraspRecord:
    """Where an object's DA²-layout annotation lives and how many grasps and pairs it holds."""

    object_id: str
    da2_file: str
    num_grasps: int
    num_pairs: int


@dataclass(frozen=True)
class ViewRecord:
    """Where one view's samples live."""

    object_id: str
    view: int
    samples_file: str
    count: int
    visible_grasps: int


@dataclass(frozen=True)
class ViewsRecord:
    """Every view's samples of one object, in view order."""

    object_id: str
    views: tuple[ViewRecord, ...]


def _stage_task(stage: str, name: str, run_name: str):
    return task(name=name, task_run_name=run_name, **cached_task_options(stage, STAGE_VERSIONS[stage]))


@_stage_task("dataset-object", "make-object", "make-object-{family}-{index}")
def make_object(store: ArtifactStore, family: str, index: int, ranges: dict[str, tuple[float, float]],
                seed: int) -> str:
    """Draw object ``index`` of a procedural family (its own seed stream) and store its union mesh."""
    def build() -> DatasetObject:
        model = sample_family(family, derived_rng(seed, "object", family, index), ranges)
        mesh_file = store.write_blob("dataset-mesh", mesh_bytes(model.mesh()), ".ply")
        return DatasetObject(model.id, model.category, model.source, 1.0, model.mass, model.center_of_mass, mesh_file)
    return store.run("dataset-object", build)


@_stage_task("dataset-object", "import-mesh", "import-mesh-{index}")
def import_mesh(store: ArtifactStore, path: str, object_id: str, category: str, digest: str, index: int,
                seed: int) -> str:
    """Load, check and DA²-normalise one local mesh; a broken mesh is stored as a failure with its reason.

    ``digest`` (the file's SHA-256) is an input only so that an edited file misses the cache.
    """
    def build() -> DatasetObject:
        try:
            mesh = load_mesh(Path(path))
        except InvalidMeshError as error:
            raise StageFailure("mesh", error.reason) from None
        mesh, scale = normalize_like_da2(mesh, derived_rng(seed, "scale", object_id))
        mesh_file = store.write_blob("dataset-mesh", mesh_bytes(mesh), ".ply")
        return DatasetObject(object_id, category, path, scale, None, None, mesh_file)
    return store.run("dataset-object", build)


@_stage_task("dataset-grasps", "annotate-grasps", "annotate-grasps")
def annotate_object(store: ArtifactStore, object_path: str, options: AnnotationOptions, seed: int) -> str:
    """Antipodal grasps and scored dual grasps of one object, as a DA²-layout h5 file."""
    obj = load(object_path, DatasetObject)

    def annotate() -> GraspRecord:
        value = obj.value
        mesh = load_mesh_file(value.mesh_file)
        grasps = annotate_grasps(mesh, options, derived_rng(seed, "grasps", value.id), value.center_of_mass,
                                 value.mass_kg)
        with tempfile.TemporaryDirectory() as folder:
            path = write_da2(Path(folder) / "grasps.h5", grasps, f"meshes/{_file_stem(value.id)}.ply", value.scale,
                             mesh_centroid=mesh.centroid)
            da2_file = store.write_blob("dataset-da2", path.read_bytes(), ".h5")
        return GraspRecord(value.id, da2_file, len(grasps), len(grasps.pairs))
    return store.pass_failure("dataset-grasps", obj) or store.run("dataset-grasps", annotate)


@_stage_task("dataset-views", "sample-views", "sample-views")
def sample_object_views(store: ArtifactStore, object_path: str, grasps_path: str, views: int, options: SampleOptions,
                        seed: int) -> str:
    """The local samples of views 0 … ``views`` − 1 of one object (each view's rotation drawn from
    its own stream, so view k's samples do not depend on how many views are asked for)."""
    obj, grasps = load(object_path, DatasetObject), load(grasps_path, GraspRecord)

    def sample() -> ViewsRecord:
        mesh = load_mesh_file(obj.value.mesh_file)
        scene, grasp_set = raycasting_scene(mesh), read_da2(grasps.value.da2_file).grasps
        records = []
        for view in range(views):
            rng = derived_rng(seed, "view", obj.value.id, view)
            rotation = random_rotations(1, rng)[0]
            samples = sample_view(scene, mesh.vertices, grasp_set, rotation, options, rng)
            samples_file = store.write_blob("dataset-samples", view_samples_bytes(samples), ".npz")
            records.append(ViewRecord(obj.value.id, view, samples_file, len(samples), samples.visible_grasps))
        return ViewsRecord(obj.value.id, tuple(records))
    return store.pass_failure("dataset-views", obj, grasps) or store.run("dataset-views", sample)


@_stage_task("dataset", "write-dataset", "write-dataset")
def assemble_dataset(store: ArtifactStore, object_paths: list[str], grasp_paths: list[str], view_paths: list[str],
                     config: DatasetConfig) -> str:
    """Shards, split, DA² files, meshes and the manifest under ``config.output_path``."""
    entries, files, skipped = [], {}, []
    for object_path, grasp_path, views in zip(object_paths, grasp_paths, view_paths, strict=True):
        obj, grasps = load(object_path, DatasetObject), load(grasp_path, GraspRecord)
        failure = obj.failure or grasps.failure
        if failure is not None:
            stage = "object" if obj.failure else "grasps"
            name = obj.value.id if obj.value else Path(object_path).name
            skipped.append({"object": name, "stage": stage, "category": failure.category, "reason": failure.reason})
            continue
        records = load(views, ViewsRecord).value.views
        stem = _file_stem(obj.value.id)
        mesh_file, grasps_file = f"meshes/{stem}.ply", f"grasps/{da2_filename(stem, obj.value.scale)}"
        files[mesh_file], files[grasps_file] = Path(obj.value.mesh_file), Path(grasps.value.da2_file)
        entries.append(ObjectEntry(
            id=obj.value.id, category=obj.value.category, source=obj.value.source, scale=obj.value.scale,
            mesh_file=mesh_file, grasps_file=grasps_file, num_grasps=grasps.value.num_grasps,
            views=tuple(read_view_samples(Path(record.samples_file)) for record in records),
        ))
    entries.sort(key=lambda entry: entry.id)
    generator = {"config": config.model_dump(mode="json"), "code_version": code_version(),
                 "stage_versions": STAGE_VERSIONS, "packages": package_versions()}
    manifest = write_dataset(config.output_path.resolve(), entries, files, skipped, config.train_fraction,
                             config.seed, config.shard_size, generator)
    return str(manifest)


def _file_stem(object_id: str) -> str:
    """A file name for an object id (``shapenet:abc`` → ``shapenet_abc``)."""
    return object_id.replace(":", "_").replace("/", "_")
