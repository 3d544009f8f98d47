# TABLE-2 with an obstacle: the table is carried 3 m (turning 30°) past a 0.3 × 0.3 × 0.9 m box that
# stands midway, 0.8 m beside the straight line: the table with the robots' 0.6 m band around it
# would hit the box on the straight line, so stage 2 must plan the object path around it. The
# direction is drawn within 40–50° (the room's diagonal) so the detour stays inside the 8 × 8 m room.
name: table2_obstacle
instruction: "Lift the table, carry it three metres past the box and turn it by thirty degrees, then put it down."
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
  translate_m: 3.0
  direction_deg: {low: 40.0, high: 50.0}
  yaw_deg: 30.0
obstacles:
  - {along: 0.5, lateral_m: 0.8, half_size_m: [0.15, 0.15, 0.45]}
