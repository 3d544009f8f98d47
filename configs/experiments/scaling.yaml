# Team-size study (reports/scaling/): N = 2 … 6 robots carry a four-leg table sized for N (the top's
# length and the mass grow with N, K = 5 N candidates) with the Tbl motion, RGB-D from the robots'
# cameras, the geometric selector. 4 episodes per N (2 instances × 2 placements). The
# report gives success, stage times, the most-loaded robot's share of the lift and f_max against N.
# Perception takes the simulator's masks (segmenter: oracle): the geometric segmenter's table prior
# ends at 2.4 m (collabot/perception/segment.py), shorter than the N = 5 and 6 tables, and the study
# is about the team, not the segmenter (with `geometric`, N = 5 and 6 fail every episode there).
kind: scaling
name: scaling
base_name: N=2
experiment:
  name: scaling
  seed: 0
  tasks:
    - task:
        name: scale_tbl
        instruction: "Lift the table, move it to the goal and turn it, then put it down."
        num_robots: 2
        num_candidates: 10
        object:
          family: table
          top_length_m: {low: 1.1, high: 1.3}
          top_width_m: {low: 0.7, high: 0.8}
          top_thickness_m: {low: 0.025, high: 0.035}
          height_m: {low: 0.72, high: 0.78}
          mass_kg: {low: 7.0, high: 9.0}
          friction: 0.8
        motion: {lift_m: [0.05, 0.10], translate_m: [1.0, 1.5], direction_deg: [0.0, 360.0], yaw_deg: [15.0, 45.0]}
        placement: {radius_m: [1.8, 3.0], min_base_separation_m: 0.8}
      episodes: 4
      instances: 2
  stages:
    perception: {source: cameras, segmenter: oracle, image_width: 320, image_height: 240}
    grasping: {friction: 0.5}
    selection: {selector: geometric}
  runner: {kind: processes, workers: 2}
variants:
  - name: N=3
    factor: robots
    level: 3
    overrides: [tasks.0.task.num_robots=3, tasks.0.task.num_candidates=15, "tasks.0.task.object.top_length_m=[1.7, 1.9]",
                "tasks.0.task.object.top_width_m=[0.8, 0.9]", "tasks.0.task.object.mass_kg=[11.0, 13.0]"]
  - name: N=4
    factor: robots
    level: 4
    overrides: [tasks.0.task.num_robots=4, tasks.0.task.num_candidates=20, "tasks.0.task.object.top_length_m=[2.2, 2.4]",
                "tasks.0.task.object.top_width_m=[0.9, 1.0]", "tasks.0.task.object.mass_kg=[15.0, 17.0]"]
  - name: N=5
    factor: robots
    level: 5
    overrides: [tasks.0.task.num_robots=5, tasks.0.task.num_candidates=25, "tasks.0.task.object.top_length_m=[2.6, 2.8]",
                "tasks.0.task.object.top_width_m=[1.0, 1.1]", "tasks.0.task.object.mass_kg=[19.0, 21.0]"]
  - name: N=6
    factor: robots
    level: 6
    overrides: [tasks.0.task.num_robots=6, tasks.0.task.num_candidates=30, "tasks.0.task.object.top_length_m=[3.0, 3.2]",
                "tasks.0.task.object.top_width_m=[1.1, 1.2]", "tasks.0.task.object.mass_kg=[23.0, 25.0]"]
