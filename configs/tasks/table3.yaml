# TABLE-3 (PROTOCOL.md, task Tbl-3): three mobile manipulators carry a large four-leg table,
# top 1.6–2.0 × 0.8–1.0 m, 10–14 kg, with K = 15 candidates.
name: table3
instruction: "Lift the large table, move it one metre and turn it by thirty degrees, then put it down."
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
  lift_m: 0.10
  translate_m: 1.0
  direction_deg: {low: 0.0, high: 360.0}
  yaw_deg: 30.0
placement:
  radius_m: {low: 1.8, high: 3.0}
  min_base_separation_m: 0.8
