# CHAIR (PROTOCOL.md, task Chr): two mobile manipulators lift a dining chair, carry it 1 m and
# turn it 30°. Seat 0.40–0.50 m, seat height 0.42–0.48 m, back top 0.80–1.00 m; a softwood
# density of 350–420 kg/m³ gives the protocol's 3–6 kg (measured 3.3–6.4 kg over 20 seeds).
name: chair
instruction: "Lift the chair, move it one metre and turn it by thirty degrees, then put it down."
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
  lift_m: 0.10
  translate_m: 1.0
  direction_deg: {low: 0.0, high: 360.0}
  yaw_deg: 30.0
