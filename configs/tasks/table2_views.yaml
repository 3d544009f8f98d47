# One TABLE-2 table (fixed dimensions and mass) for the prompt ablation: every seed keeps the table
# and draws a new robot placement, so the views differ and the object does not.
name: table2_views
instruction: "Lift the table, move it one metre and turn it by thirty degrees, then put it down."
num_robots: 2
num_candidates: 10
object:
  family: table
  top_length_m: {low: 1.2, high: 1.2}
  top_width_m: {low: 0.8, high: 0.8}
  top_thickness_m: {low: 0.03, high: 0.03}
  height_m: {low: 0.75, high: 0.75}
  leg_width_m: {low: 0.045, high: 0.045}
  leg_inset_m: {low: 0.06, high: 0.06}
  mass_kg: {low: 8.0, high: 8.0}
