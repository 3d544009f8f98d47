# The paper's dataset size: 752 large indoor objects x 10 random SO(3) views, about 89k local samples
# (paper: 88,976), object-level 70/30 split. Add `shapenet: {root: /path/to/ShapeNetCore.v2}` to mix in
# real meshes a user has on disk (DA2-normalised; broken meshes are skipped and listed in the manifest).
kind: dataset
name: paper
seed: 0
objects:
  families:
    table_rect: {count: 58}
    table_round: {count: 58}
    table_pedestal: {count: 58}
    table_trestle: {count: 58}
    chair: {count: 58}
    chair_slatted: {count: 58}
    armchair: {count: 58}
    bench: {count: 58}
    stool: {count: 58}
    desk: {count: 58}
    shelf: {count: 58}
    cabinet: {count: 57}
    crate: {count: 57}
samples:
  views_per_object: 10
  samples_per_view: 12
train_fraction: 0.7
shard_size: 4096
task_runner: processes  # steady state ~52 samples/s through Prefect here, threads ~46 (benchmarks/dataset_throughput.py --flow)
