# The Diffusion Policy baseline at the budget a 2-core CPU machine affords in about an hour
# (reports/dp_baseline/): 10 demonstrations per task instead of the paper's 50, a 1.5 M-parameter
# U-Net, 30 epochs at batch 64 (~2,800 optimizer steps per task), two trainings side by side.
# configs/baselines/dp.yaml is the paper's budget (50 demonstrations, 100 epochs) for a GPU.
kind: dp_baseline
name: dp_baseline
experiment: ../experiments/table3.yaml
experiment_overrides: [videos=0]
demonstrations: {demos_per_task: 10, max_attempts_per_task: 40}
policy: {down_dims: [32, 64, 128], num_inference_steps: 100, sampler: ddpm}
training: {epochs: 30, batch_size: 64, lr: 1.0e-3, warmup_steps: 100, threads: 1}
evaluation: {time_limit_factor: 1.25}
runner: {kind: processes, workers: 2}
collabot_episodes: ../../reports/paper/table3/episodes.csv
report_dir: reports/dp_baseline
