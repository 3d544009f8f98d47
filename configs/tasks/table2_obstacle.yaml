# TABLE-2 with an obstacle: the table starts 1.5 m off the room's centre on its diagonal and is
# carried 4.2 m along it (turning 30°) past a 0.3 × 0.3 × 0.9 m box that stands midway, 0.8 m beside
# the straight line. Carried by two robots the formation is up to 3.6 m long, so on the straight
# line it would hit the box: stage 2 must plan the object path around it. The box is 2.2 m from the
# start and goal centres, and the formation stays inside the 8 × 8 m room at both ends.
name: table2_obstacle
instruction: "Lift the table, carry it past the box to the far side of the room and turn it by thirty degrees, then put it down."
num_robots: 2
num_candidates: 10
object:
  family: table
  top_length_m: {low: 1.1, high: 1.3}
  top_width_m: {low: 0.7, high: 0.9}
  height_m: {low: 0.72, high: 0.78}
  mass_kg: {low: 6.0, high: 10.0}
start:
  position_m: [-1.5, -1.5]
motion:
  lift_m: 0.10
  translate_m: 4.2
  direction_deg: {low: 40.0, high: 50.0}
  yaw_deg: 30.0
obstacles:
  - {along: 0.5, lateral_m: 0.8, half_size_m: [0.15, 0.15, 0.45]}
