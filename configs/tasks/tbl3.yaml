# Tbl-3 (PROTOCOL.md, Table III): three mobile manipulators carry a large four-leg table
# (top 1.6–2.0 × 0.8–1.0 m, 10–14 kg, K = 15 candidates) with the Tbl motion.
name: tbl3
instruction: "Lift the large table, move it to the goal and turn it, then put it down."
num_robots: 3
num_candidates: 15
object:
  family: table
  top_length_m: {low: 1.6, high: 2.0}
  top_width_m: {low: 0.8, high: 1.0}
  top_thickness_m: {low: 0.025, high: 0.035}
  height_m: {low: 0.72, high: 0.78}
  mass_kg: {low: 10.0, high: 14.0}
  friction: 0.8
motion:
  lift_m: [0.05, 0.10]
  translate_m: [1.0, 1.5]
  direction_deg: [0.0, 360.0]
  yaw_deg: [15.0, 45.0]
placement:
  radius_m: [1.8, 3.0]
  min_base_separation_m: 0.8
