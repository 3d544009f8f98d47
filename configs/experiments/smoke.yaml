# Three seeded TABLE-2 episodes end to end: the README's `make reproduce`.
name: smoke
seed: 0
tasks:
  - task: ../tasks/table2.yaml
    episodes: 3
stages:
  # RGB-D from each robot's mast camera, geometric segmentation (no simulator masks), fusion
  perception: {source: cameras, segmenter: geometric, image_width: 320, image_height: 240}
  grasping: {friction: 0.5}
  selection: {selector: geometric}
report_dir: reports/smoke
