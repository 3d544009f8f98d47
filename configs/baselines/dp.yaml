# The Diffusion Policy baseline of Table III (issue: the paper's DP row, measured): CollaBot's
# Table III experiment is the expert (50 successful rollouts per task, recorded at 10 Hz), one
# low-dimensional Diffusion Policy is trained per task, and each is evaluated on the experiment's
# own 10 episodes per task. collabot_episodes puts CollaBot's measured row of the same episodes
# beside it.
kind: dp_baseline
name: dp_baseline_full
experiment: ../experiments/table3.yaml
experiment_overrides: [videos=0]
demonstrations: {demos_per_task: 50, max_attempts_per_task: 150}
policy: {down_dims: [64, 128, 256], num_inference_steps: 100, sampler: ddpm}
training: {epochs: 100, batch_size: 256, lr: 1.0e-4}
evaluation: {time_limit_factor: 1.25}
runner: {kind: processes, workers: 2}
collabot_episodes: ../../reports/paper/table3/episodes.csv
report_dir: reports/dp_baseline_full
