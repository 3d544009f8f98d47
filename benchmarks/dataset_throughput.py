"""Dataset generation throughput: samples per second on this machine and the paper-size projection.

Runs the library functions the dataset tasks call (build object → annotate grasps → 10 views of
local samples) at the paper config's settings on objects of every family, once in one process and
once in a pool of ``--workers`` processes, and prints samples/s and the projected time for the
paper's 752 objects × 10 views. Prefect's per-task overhead is not included (see the note printed).

    python benchmarks/dataset_throughput.py [--objects-per-family 2] [--workers 2]
"""

from __future__ import annotations

import argparse
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from collabot.config import load_run_config
from collabot.data.annotate import annotate_grasps, raycasting_scene
from collabot.data.dataset_object import derived_rng
from collabot.data.local_samples import random_rotations, sample_view
from collabot.objects import FAMILIES, sample_family

PAPER = Path(__file__).resolve().parents[1] / "configs" / "datasets" / "paper.yaml"


def generate_object(job: tuple[str, int]) -> tuple[int, float, float, int]:
    """One object end to end; returns (samples, annotation seconds, sampling seconds, grasps)."""
    family, index = job
    config = load_run_config(PAPER)
    model = sample_family(family, derived_rng(0, "object", family, index))
    mesh = model.mesh()
    started = time.perf_counter()
    grasps = annotate_grasps(mesh, config.annotation, derived_rng(0, "grasps", model.id), model.center_of_mass,
                             model.mass)
    annotated = time.perf_counter()
    scene, samples = raycasting_scene(mesh), 0
    for view in range(config.samples.views_per_object):
        rng = derived_rng(0, "view", model.id, view)
        samples += len(sample_view(scene, mesh.vertices, grasps, random_rotations(1, rng)[0], config.samples, rng))
    return samples, annotated - started, time.perf_counter() - annotated, len(grasps)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--objects-per-family", type=int, default=2)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    config = load_run_config(PAPER)
    paper_objects = sum(entry.count for entry in config.objects.families.values())
    jobs = [(family, index) for family in sorted(FAMILIES) for index in range(args.objects_per_family)]
    generate_object(jobs[0])  # warm-up: imports, cvxpy problem construction

    started = time.perf_counter()
    serial = [generate_object(job) for job in jobs]
    serial_s = time.perf_counter() - started
    samples = sum(row[0] for row in serial)
    print(f"objects: {len(jobs)} ({args.objects_per_family} per family, {len(FAMILIES)} families), "
          f"{samples} samples, {sum(row[3] for row in serial) / len(jobs):.0f} grasps per object")
    print(f"per object: annotation {sum(r[1] for r in serial) / len(jobs):.2f} s, "
          f"{config.samples.views_per_object} views {sum(r[2] for r in serial) / len(jobs):.2f} s")
    print(f"1 process: {samples / serial_s:.1f} samples/s")

    with ProcessPoolExecutor(args.workers) as pool:
        list(pool.map(generate_object, jobs[: args.workers]))  # warm the workers
        started = time.perf_counter()
        parallel = list(pool.map(generate_object, jobs))
        parallel_s = time.perf_counter() - started
    rate = sum(row[0] for row in parallel) / parallel_s
    per_object = sum(row[0] for row in parallel) / len(jobs)
    projected = paper_objects * per_object / rate
    print(f"{args.workers} processes: {rate:.1f} samples/s ({rate / (samples / serial_s):.2f}x one process)")
    print(f"paper size: {paper_objects} objects x {config.samples.views_per_object} views = "
          f"{paper_objects * per_object:.0f} samples projected, {projected / 60:.1f} min at {rate:.1f} samples/s "
          f"(target: <= 30 min, >= 50 samples/s)")
    print("note: excludes Prefect's per-task overhead; the flow runs one task per object and per object x view")


if __name__ == "__main__":
    main()
