# Tilted TABLE (PROTOCOL.md): the Tbl table rests tipped 20–35° over the two legs on its −y side,
# the top's edge on a support block; two robots bring it upright onto its four legs in place.
name: tilted_table
instruction: "The table has tipped over onto a block. Set it upright on its four legs."
num_robots: 2
num_candidates: 10
object:
  family: table
  top_length_m: {low: 1.0, high: 1.6}
  top_width_m: {low: 0.6, high: 0.9}
  height_m: {low: 0.70, high: 0.78}
  mass_kg: {low: 6.0, high: 10.0}
start:
  tilt_deg: {low: 20.0, high: 35.0}
motion:
  lift_m: 0.0
  translate_m: 0.0
  yaw_deg: 0.0
