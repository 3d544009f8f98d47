# Three seeded TABLE-2 episodes end to end: the README's `make reproduce`.
name: smoke
seed: 0
tasks:
  - task: ../tasks/table2.yaml
    episodes: 3
stages:
  perception: {source: mesh, num_points: 6000, noise_std_m: 0.002}
  grasping: {friction: 0.5}
  selection: {selector: geometric}
report_dir: reports/smoke
