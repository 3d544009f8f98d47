# Table III (PROTOCOL.md): the paper's five tasks, 10 episodes each (5 object instances × 2 seeded
# robot placements), RGB-D from the robots' cameras, geometric segmentation, the model-free
# geometric selector, OMPL object paths, physical grasps in robosuite. The success and failure
# tables come out in the paper's layout beside its numbers; the first episode of each task gets
# a video and an image sheet under reports/table3/episodes/.
name: table3
seed: 0
tasks:
  - {task: ../tasks/tbl.yaml, episodes: 10, instances: 5}
  - {task: ../tasks/chr.yaml, episodes: 10, instances: 5}
  - {task: ../tasks/flip_chr.yaml, episodes: 10, instances: 5}
  - {task: ../tasks/align.yaml, episodes: 10, instances: 5}
  - {task: ../tasks/tbl3.yaml, episodes: 10, instances: 5}
stages:
  perception: {source: cameras, segmenter: geometric, image_width: 320, image_height: 240}
  grasping: {friction: 0.5}
  selection: {selector: geometric}
layout: table3
videos: 1
report_dir: reports/table3
