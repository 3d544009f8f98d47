"""Dataset generation throughput: samples per second on this machine and the paper-size projection.

Runs the library functions the dataset tasks call (build object → annotate grasps → 10 views of
local samples) at the paper config's settings on objects of every family, once in one process and
once in a pool of ``--workers`` processes, and prints samples/s and the projected time for the
paper's 752 objects × 10 views.

    python benchmarks/dataset_throughput.py [--objects-per-family 2] [--workers 2] [--flow]

With ``--flow`` the same objects also go through ``collabot run`` with the thread and the process
task runner, which adds Prefect's per-task cost (state changes through its API, result files).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import yaml

from collabot.config import load_run_config
from collabot.data.annotate import annotate_grasps
from collabot.data.dataset_object import derived_rng
from collabot.data.local_samples import random_rotations, sample_view
from collabot.grasping.clearance import raycasting_scene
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
    parser.add_argument("--flow", action="store_true", help="also time the Prefect flow with threads and processes")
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
    if args.flow:
        flow_figures(args.objects_per_family, args.workers, paper_objects)


def flow_figures(per_family: int, workers: int, paper_objects: int) -> None:
    """The same objects through ``collabot run`` (Prefect: three tasks per object, and the assembly)."""
    with tempfile.TemporaryDirectory() as folder:
        root = Path(folder)
        config = yaml.safe_load(PAPER.read_text())
        config["objects"]["families"] = {family: {"count": per_family} for family in sorted(FAMILIES)}
        config.update(name="throughput", output_dir=str(root / "data"), max_workers=workers)
        for runner in ("threads", "processes"):
            config["task_runner"] = runner
            path = root / f"{runner}.yaml"
            path.write_text(yaml.safe_dump(config))
            state = root / f"state-{runner}"
            env = {**os.environ, "COLLABOT_STATE": str(state), "PREFECT_HOME": str(state / "prefect"),
                   "PREFECT_RESULTS_LOCAL_STORAGE_PATH": str(state / "results"),
                   "COLLABOT_ARTIFACTS": str(state / "artifacts")}
            env.pop("PREFECT_API_URL", None)
            times = []
            for _ in range(2):  # the second run finds every task cached: server start-up plus cache lookups
                started = time.perf_counter()
                subprocess.run([sys.executable, "-m", "flows.cli", "run", str(path)], env=env, check=True,
                               capture_output=True)
                times.append(time.perf_counter() - started)
            samples = json.loads((root / "data" / "manifest.json").read_text())["counts"]["samples"]
            rate = samples / times[0]
            tasks = len(FAMILIES) * per_family * 3 + 1
            print(f"flow ({runner}, {workers} workers): {samples} samples in {times[0]:.0f} s = {rate:.1f} samples/s "
                  f"({tasks} tasks; all-cached rerun {times[1]:.0f} s); paper size projected "
                  f"{paper_objects * samples / (len(FAMILIES) * per_family) / rate / 60:.1f} min")


if __name__ == "__main__":
    main()
