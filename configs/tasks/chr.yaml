# Chr (PROTOCOL.md, Table III): the Tbl motion with a dining chair. Seat 0.40–0.50 m, seat
# height 0.42–0.48 m, back top 0.80–1.00 m; softwood density 350–420 kg/m³ gives 3–6 kg.
name: chr
instruction: "Lift the chair, move it to the goal and turn it, then put it down."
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
  lift_m: [0.05, 0.10]
  translate_m: [1.0, 1.5]
  direction_deg: [0.0, 360.0]
  yaw_deg: [15.0, 45.0]
