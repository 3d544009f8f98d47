# What a longer training buys: dp_cpu.yaml's Tbl policy trained 4x as long (120 epochs, ~11,000
# optimizer steps) on the same 10 demonstrations, evaluated on the same 10 Table III episodes
# (the experiment below is table3.yaml's first task with its stages, so seeds, scenes and
# demonstrations are shared and come from the cache). Report: reports/dp_baseline_long_tbl/.
kind: dp_baseline
name: dp_cpu_long_tbl
experiment:
  name: table3
  seed: 0
  tasks:
    - {task: ../tasks/tbl.yaml, episodes: 10, instances: 5}
  stages:
    perception: {source: cameras, segmenter: geometric, image_width: 320, image_height: 240}
    grasping: {friction: 0.5}
    selection: {selector: geometric}
demonstrations: {demos_per_task: 10, max_attempts_per_task: 40}
policy: {down_dims: [32, 64, 128], num_inference_steps: 100, sampler: ddpm}
training: {epochs: 120, batch_size: 64, lr: 1.0e-3, warmup_steps: 100, threads: 2}
evaluation: {time_limit_factor: 1.25}
runner: {kind: processes, workers: 2}
collabot_episodes: ../../reports/paper/table3/episodes.csv
report_dir: reports/dp_baseline_long_tbl
