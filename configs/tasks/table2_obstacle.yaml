# TABLE-2 with an obstacle: the table is carried 2 m (turning 30°) past a 0.4 × 0.4 × 0.9 m box that
# stands midway on the straight line, so stage 2 must plan the object path around it.
name: table2_obstacle
instruction: "Lift the table, carry it two metres past the box and turn it by thirty degrees, then put it down."
num_robots: 2
num_candidates: 10
object:
  family: table
  top_length_m: {low: 1.1, high: 1.3}
  top_width_m: {low: 0.7, high: 0.9}
  height_m: {low: 0.72, high: 0.78}
  mass_kg: {low: 6.0, high: 10.0}
motion:
  lift_m: 0.10
  translate_m: 2.0
  direction_deg: {low: 0.0, high: 360.0}
  yaw_deg: 30.0
obstacles:
  - {along: 0.5, lateral_m: 0.0, half_size_m: [0.2, 0.2, 0.45]}
