# Align (PROTOCOL.md, Table III): carry a chair 1.0–1.5 m and set it down beside a static table's
# long side, facing it, 0.10–0.20 m from its edge. The table stands square to the room (the
# scene's boxes are axis-aligned), so the chair travels along −x and turns 90° to face it. The
# protocol fixes no distance: 1.8–2.3 m leaves room for a robot on the chair's table side at the
# start (at 1.0–1.5 m its base stood within 0.35 m of the table's edge).
name: align
instruction: "Lift the chair, carry it to the table and put it down beside the table, facing it."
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
  translate_m: [1.8, 2.3]
  direction_deg: 180.0
  yaw_deg: 90.0
fixture:
  top_length_m: [1.2, 1.4]
  top_width_m: [0.7, 0.8]
  height_m: [0.72, 0.76]
  clearance_m: [0.10, 0.20]
