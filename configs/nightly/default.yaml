# The nightly benchmark (deployed as nightly-benchmark/default): figures compared with the
# previous night's in reports/nightly/, regressions flagged.
#
# Suite: the smoke experiment's three seeded TABLE-2 episodes, end to end with the mast cameras
# (perception is a stage worth timing: `source: mesh` would skip it). About 25 s per episode on
# an idle 2-core machine, dominated by the rollout's physics; with the micro-benchmarks (~15 s)
# and the Prefect server's start a night took 2.5-3 min on 2 cores shared with other work (load
# 5-7). Three episodes make a success rate of 0, 1/3, 2/3 or 1: one more failure is always flagged.
kind: nightly
name: default
experiment: ../experiments/smoke.yaml
experiment_overrides:
  - name=nightly-smoke  # its flow runs show as experiment-nightly-smoke, apart from `make reproduce`'s
micro: [grasp_metrics, object_path, toppra, rollout]
repeats: 5
thresholds:
  success_drop: 0.1  # absolute drop of a task's success rate
  time_increase: 0.25  # relative increase of a time (or of the time a real-time factor stands for)
  min_time_increase_s: 0.05  # millisecond stages must also grow by this much
history_dir: reports/nightly
