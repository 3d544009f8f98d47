# Flip Chr (PROTOCOL.md, Table III): two robots lift an upright chair, turn it 90° about its
# lateral (x) axis and lay it on its back in place; no path constraint, goal within 5 cm / 15°.
name: flip_chr
instruction: "Lay the chair down on its back."
num_robots: 2
num_candidates: 10
object:
  family: chair
  ranges:
    seat_width_m: [0.40, 0.50]
    seat_depth_m: [0.40, 0.50]
    seat_height_m: [0.42, 0.48]
    back_height_m: [0.38, 0.52]
    density_kg_m3: [350.0, 420.0]
motion:
  lift_m: 0.05
  translate_m: 0.0
  yaw_deg: 0.0
  flip_deg: 90.0
angle_tolerance_deg: 15.0
