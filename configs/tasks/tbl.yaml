# Tbl (PROTOCOL.md, Table III): two mobile manipulators lift a four-leg table 5–10 cm, carry it
# 1.0–1.5 m in a seeded direction while turning it 15–45° about z, and put it down.
name: tbl
instruction: "Lift the table, move it to the goal and turn it, then put it down."
num_robots: 2
num_candidates: 10
object:
  family: table
  top_length_m: {low: 1.0, high: 1.6}
  top_width_m: {low: 0.6, high: 0.9}
  top_thickness_m: {low: 0.025, high: 0.035}
  height_m: {low: 0.70, high: 0.78}
  mass_kg: {low: 6.0, high: 10.0}
  friction: 0.8
motion:
  lift_m: [0.05, 0.10]
  translate_m: [1.0, 1.5]
  direction_deg: [0.0, 360.0]
  yaw_deg: [15.0, 45.0]
