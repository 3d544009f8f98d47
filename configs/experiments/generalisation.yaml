# The generalisation benchmark (reports/generalisation/): furniture, team sizes and obstacles beyond
# the five Table III tasks, run as a new user would, with the documented keys only. Every library
# family a team can pinch with two robots; longer tables and benches with three and four; a table sized for six; and
# box obstacles near the start, on the path and at the goal. Masses are given for the team
# (object.mass_kg: 3–10 kg for two robots, 11–13 kg for three, 15–17 for four, 23–25 for six, as the
# Table III and scaling objects): the library's default densities make solid-wood furniture of
# 20–54 kg, beyond what two UR5e arms hold (IK refuses it: a joint would need over 100 % torque).
# Every family but the closed cabinet: its sides, top and doors meet flush, so it has no edge a
# parallel-jaw gripper can pinch (the edge sampler finds none: tests/test_strips.py), and no team
# of pinching robots can carry it. 3 episodes per task (75 in all), RGB-D
# from the robots' cameras, the geometric segmenter (its size prior derived from each task's object),
# the geometric selector with up to three grasp sets. Report: success by family × N × obstacles with
# 95 % Wilson intervals (generalisation.md, generalisation_summary.md) and every failure's sheet.
name: generalisation
seed: 0
tasks:
  - task:
      name: armchair-n2
      instruction: "Lift it, carry it to the goal and turn it, then put it down."
      num_robots: 2
      num_candidates: 10
      object: {family: armchair, mass_kg: [7.0, 9.0]}
      motion: {lift_m: [0.05, 0.10], translate_m: [1.0, 1.5], direction_deg: [0.0, 360.0], yaw_deg: [15.0, 45.0]}
    episodes: 3
  - task:
      name: bench-n2
      instruction: "Lift it, carry it to the goal and turn it, then put it down."
      num_robots: 2
      num_candidates: 10
      object: {family: bench, mass_kg: [7.0, 9.0]}
      motion: {lift_m: [0.05, 0.10], translate_m: [1.0, 1.5], direction_deg: [0.0, 360.0], yaw_deg: [15.0, 45.0]}
    episodes: 3
  - task:
      name: chair-n2
      instruction: "Lift it, carry it to the goal and turn it, then put it down."
      num_robots: 2
      num_candidates: 10
      object: {family: chair, mass_kg: [5.0, 7.0]}
      motion: {lift_m: [0.05, 0.10], translate_m: [1.0, 1.5], direction_deg: [0.0, 360.0], yaw_deg: [15.0, 45.0]}
    episodes: 3
  - task:
      name: chair_slatted-n2
      instruction: "Lift it, carry it to the goal and turn it, then put it down."
      num_robots: 2
      num_candidates: 10
      object: {family: chair_slatted, mass_kg: [4.0, 6.0]}
      motion: {lift_m: [0.05, 0.10], translate_m: [1.0, 1.5], direction_deg: [0.0, 360.0], yaw_deg: [15.0, 45.0]}
    episodes: 3
  - task:
      name: crate-n2
      instruction: "Lift it, carry it to the goal and turn it, then put it down."
      num_robots: 2
      num_candidates: 10
      object: {family: crate, mass_kg: [4.0, 6.0]}
      motion: {lift_m: [0.05, 0.10], translate_m: [1.0, 1.5], direction_deg: [0.0, 360.0], yaw_deg: [15.0, 45.0]}
    episodes: 3
  - task:
      name: desk-n2
      instruction: "Lift it, carry it to the goal and turn it, then put it down."
      num_robots: 2
      num_candidates: 10
      object: {family: desk, mass_kg: [8.0, 10.0]}
      motion: {lift_m: [0.05, 0.10], translate_m: [1.0, 1.5], direction_deg: [0.0, 360.0], yaw_deg: [15.0, 45.0]}
    episodes: 3
  - task:
      name: shelf-n2
      instruction: "Lift it, carry it to the goal and turn it, then put it down."
      num_robots: 2
      num_candidates: 10
      object: {family: shelf, mass_kg: [8.0, 10.0]}
      motion: {lift_m: [0.05, 0.10], translate_m: [1.0, 1.5], direction_deg: [0.0, 360.0], yaw_deg: [15.0, 45.0]}
    episodes: 3
  - task:
      name: stool-n2
      instruction: "Lift it, carry it to the goal and turn it, then put it down."
      num_robots: 2
      num_candidates: 10
      object: {family: stool, mass_kg: [3.0, 5.0]}
      motion: {lift_m: [0.05, 0.10], translate_m: [1.0, 1.5], direction_deg: [0.0, 360.0], yaw_deg: [15.0, 45.0]}
    episodes: 3
  - task:
      name: table_pedestal-n2
      instruction: "Lift it, carry it to the goal and turn it, then put it down."
      num_robots: 2
      num_candidates: 10
      object: {family: table_pedestal, mass_kg: [7.0, 9.0]}
      motion: {lift_m: [0.05, 0.10], translate_m: [1.0, 1.5], direction_deg: [0.0, 360.0], yaw_deg: [15.0, 45.0]}
    episodes: 3
  - task:
      name: table_rect-n2
      instruction: "Lift it, carry it to the goal and turn it, then put it down."
      num_robots: 2
      num_candidates: 10
      object: {family: table_rect, mass_kg: [7.0, 9.0]}
      motion: {lift_m: [0.05, 0.10], translate_m: [1.0, 1.5], direction_deg: [0.0, 360.0], yaw_deg: [15.0, 45.0]}
    episodes: 3
  - task:
      name: table_round-n2
      instruction: "Lift it, carry it to the goal and turn it, then put it down."
      num_robots: 2
      num_candidates: 10
      object: {family: table_round, mass_kg: [7.0, 9.0]}
      motion: {lift_m: [0.05, 0.10], translate_m: [1.0, 1.5], direction_deg: [0.0, 360.0], yaw_deg: [15.0, 45.0]}
    episodes: 3
  - task:
      name: table_trestle-n2
      instruction: "Lift it, carry it to the goal and turn it, then put it down."
      num_robots: 2
      num_candidates: 10
      object: {family: table_trestle, mass_kg: [8.0, 10.0]}
      motion: {lift_m: [0.05, 0.10], translate_m: [1.0, 1.5], direction_deg: [0.0, 360.0], yaw_deg: [15.0, 45.0]}
    episodes: 3
  - task:
      name: table_rect-n3
      instruction: "Lift it, carry it to the goal and turn it, then put it down."
      num_robots: 3
      num_candidates: 15
      object: {family: table_rect, ranges: {top_length_m: [1.7, 1.9]}, mass_kg: [11.0, 13.0]}
      motion: {lift_m: [0.05, 0.10], translate_m: [1.0, 1.5], direction_deg: [0.0, 360.0], yaw_deg: [15.0, 45.0]}
    episodes: 3
  - task:
      name: bench-n3
      instruction: "Lift it, carry it to the goal and turn it, then put it down."
      num_robots: 3
      num_candidates: 15
      object: {family: bench, ranges: {seat_length_m: [1.5, 1.8]}, mass_kg: [11.0, 13.0]}
      motion: {lift_m: [0.05, 0.10], translate_m: [1.0, 1.5], direction_deg: [0.0, 360.0], yaw_deg: [15.0, 45.0]}
    episodes: 3
  - task:
      name: table_trestle-n4
      instruction: "Lift it, carry it to the goal and turn it, then put it down."
      num_robots: 4
      num_candidates: 20
      object: {family: table_trestle, ranges: {top_length_m: [2.2, 2.4], top_width_m: [0.85, 0.95]}, mass_kg: [15.0, 17.0]}
      motion: {lift_m: [0.05, 0.10], translate_m: [1.0, 1.5], direction_deg: [0.0, 360.0], yaw_deg: [15.0, 45.0]}
    episodes: 3
  - task:
      name: table-n4
      instruction: "Lift it, carry it to the goal and turn it, then put it down."
      num_robots: 4
      num_candidates: 20
      object: {family: table, top_length_m: [2.2, 2.4], top_width_m: [0.9, 1.0], mass_kg: [15.0, 17.0]}
      motion: {lift_m: [0.05, 0.10], translate_m: [1.0, 1.5], direction_deg: [0.0, 360.0], yaw_deg: [15.0, 45.0]}
    episodes: 3
  - task:
      name: table-n6
      instruction: "Lift it, carry it to the goal and turn it, then put it down."
      num_robots: 6
      num_candidates: 30
      object: {family: table, top_length_m: [3.0, 3.2], top_width_m: [1.1, 1.2], mass_kg: [23.0, 25.0]}
      motion: {lift_m: [0.05, 0.10], translate_m: [1.0, 1.5], direction_deg: [0.0, 360.0], yaw_deg: [15.0, 45.0]}
    episodes: 3
  - task:
      name: table_rect-n2-start
      instruction: "Lift it, carry it past the box to the goal and turn it, then put it down."
      num_robots: 2
      num_candidates: 10
      object: {family: table_rect, mass_kg: [7.0, 9.0]}
      start: {position_m: [0.0, 0.0]}
      motion: {lift_m: 0.10, translate_m: [2.0, 2.4], direction_deg: [0.0, 360.0], yaw_deg: [15.0, 45.0]}
      obstacles: [{along: 0.0, lateral_m: 1.3, half_size_m: [0.2, 0.2, 0.4]}]
    episodes: 3
  - task:
      name: chair-n2-start
      instruction: "Lift it, carry it past the box to the goal and turn it, then put it down."
      num_robots: 2
      num_candidates: 10
      object: {family: chair, mass_kg: [5.0, 7.0]}
      start: {position_m: [0.0, 0.0]}
      motion: {lift_m: 0.10, translate_m: [2.0, 2.4], direction_deg: [0.0, 360.0], yaw_deg: [15.0, 45.0]}
      obstacles: [{along: 0.0, lateral_m: 1.0, half_size_m: [0.2, 0.2, 0.4]}]
    episodes: 3
  - task:
      name: table_rect-n2-path
      instruction: "Lift it, carry it past the box to the goal and turn it, then put it down."
      num_robots: 2
      num_candidates: 10
      object: {family: table_rect, mass_kg: [7.0, 9.0]}
      start: {position_m: [0.0, 0.0]}
      motion: {lift_m: 0.10, translate_m: [2.0, 2.4], direction_deg: [0.0, 360.0], yaw_deg: [15.0, 45.0]}
      obstacles: [{along: 0.5, lateral_m: 0.7, half_size_m: [0.2, 0.2, 0.4]}]
    episodes: 3
  - task:
      name: bench-n2-path
      instruction: "Lift it, carry it past the box to the goal and turn it, then put it down."
      num_robots: 2
      num_candidates: 10
      object: {family: bench, mass_kg: [7.0, 9.0]}
      start: {position_m: [0.0, 0.0]}
      motion: {lift_m: 0.10, translate_m: [2.0, 2.4], direction_deg: [0.0, 360.0], yaw_deg: [15.0, 45.0]}
      obstacles: [{along: 0.5, lateral_m: 0.7, half_size_m: [0.2, 0.2, 0.4]}]
    episodes: 3
  - task:
      name: desk-n2-path
      instruction: "Lift it, carry it past the box to the goal and turn it, then put it down."
      num_robots: 2
      num_candidates: 10
      object: {family: desk, mass_kg: [8.0, 10.0]}
      start: {position_m: [0.0, 0.0]}
      motion: {lift_m: 0.10, translate_m: [2.0, 2.4], direction_deg: [0.0, 360.0], yaw_deg: [15.0, 45.0]}
      obstacles: [{along: 0.5, lateral_m: 0.7, half_size_m: [0.2, 0.2, 0.4]}]
    episodes: 3
  - task:
      name: table_rect-n2-goal
      instruction: "Lift it, carry it past the box to the goal and turn it, then put it down."
      num_robots: 2
      num_candidates: 10
      object: {family: table_rect, mass_kg: [7.0, 9.0]}
      start: {position_m: [0.0, 0.0]}
      motion: {lift_m: 0.10, translate_m: [2.0, 2.4], direction_deg: [0.0, 360.0], yaw_deg: [15.0, 45.0]}
      obstacles: [{along: 1.0, lateral_m: 1.3, half_size_m: [0.2, 0.2, 0.4]}]
    episodes: 3
  - task:
      name: chair-n2-goal
      instruction: "Lift it, carry it past the box to the goal and turn it, then put it down."
      num_robots: 2
      num_candidates: 10
      object: {family: chair, mass_kg: [5.0, 7.0]}
      start: {position_m: [0.0, 0.0]}
      motion: {lift_m: 0.10, translate_m: [2.0, 2.4], direction_deg: [0.0, 360.0], yaw_deg: [15.0, 45.0]}
      obstacles: [{along: 1.0, lateral_m: 1.0, half_size_m: [0.2, 0.2, 0.4]}]
    episodes: 3
  - task:
      name: crate-n2-goal
      instruction: "Lift it, carry it past the box to the goal and turn it, then put it down."
      num_robots: 2
      num_candidates: 10
      object: {family: crate, mass_kg: [4.0, 6.0]}
      start: {position_m: [0.0, 0.0]}
      motion: {lift_m: 0.10, translate_m: [2.0, 2.4], direction_deg: [0.0, 360.0], yaw_deg: [15.0, 45.0]}
      obstacles: [{along: 1.0, lateral_m: 1.1, half_size_m: [0.2, 0.2, 0.4]}]
    episodes: 3
stages:
  perception: {source: cameras, segmenter: geometric, image_width: 320, image_height: 240}
  grasping: {friction: 0.5}
  selection: {selector: geometric}
runner: {kind: processes, workers: 2}
layout: generalisation
failure_visuals: true
report_dir: reports/generalisation
