# TABLE-2 with a box beside the straight path (configs/tasks/table2_obstacle.yaml): stage 2 plans
# the object path around it with OMPL; five seeded episodes in simulation.
name: obstacle
seed: 0
tasks:
  - task: ../tasks/table2_obstacle.yaml
    episodes: 5
stages:
  perception: {source: cameras, segmenter: geometric, image_width: 320, image_height: 240}
  grasping: {friction: 0.5}
  selection: {selector: geometric}
report_dir: reports/obstacle
