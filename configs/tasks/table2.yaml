# TABLE-2: two mobile manipulators lift a four-leg table ~10 cm, carry it 1 m in a seeded
# direction while turning it 30° about z, and put it down (issue: first collaborative episode).
name: table2
instruction: "Lift the table, move it one metre and turn it by thirty degrees, then put it down."
num_robots: 2
num_candidates: 10
object:
  family: table
  top_length_m: {low: 1.1, high: 1.3}
  top_width_m: {low: 0.7, high: 0.9}
  top_thickness_m: {low: 0.025, high: 0.035}
  height_m: {low: 0.72, high: 0.78}
  mass_kg: {low: 6.0, high: 10.0}
  friction: 0.8
robot:
  arm: UR5e
  base: OmronMobileBase
  gripper: Robotiq85Gripper
motion:
  lift_m: 0.10
  translate_m: 1.0
  direction_deg: {low: 0.0, high: 360.0}
  yaw_deg: 30.0
placement:
  radius_m: {low: 1.5, high: 3.0}
  min_base_separation_m: 0.8
