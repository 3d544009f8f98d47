# Robustness study (reports/robustness/): the Tbl task of Table III (RGB-D from the robots'
# cameras, geometric segmentation and selector) with one factor changed at a time from the nominal
# base, each at two levels beside the nominal one. Physical factors change the simulated object only
# (perception, grasping and planning keep the nominal model, as a real team plans with a model that
# is off): the fingers' friction on the object (nominal: MuJoCo's 1.0 of the pads), the mass ±30 %,
# the centre of mass moved along the top's length. Sensor factors change what the cameras report:
# Gaussian depth noise, and camera poses the robots believe off by a Gaussian offset per axis and a
# turn (level k: k cm and k degrees). 6 episodes per row (3 instances × 2 placements), 11 rows.
kind: robustness
name: robustness
base_name: nominal
experiment:
  name: robustness
  seed: 0
  tasks:
    - {task: ../tasks/tbl.yaml, episodes: 6, instances: 3}
  stages:
    perception: {source: cameras, segmenter: geometric, image_width: 320, image_height: 240}
    grasping: {friction: 0.5}
    selection: {selector: geometric}
  runner: {kind: processes, workers: 2}
nominal:
  friction: 1.0
  mass scale: 1.0
  "CoM offset [m]": 0.0
  "depth noise [m]": 0.0
  "camera pose noise [cm, °]": 0.0
variants:
  - {name: "friction 0.4", factor: friction, level: 0.4, overrides: [stages.perturbation.friction=0.4]}
  - {name: "friction 0.6", factor: friction, level: 0.6, overrides: [stages.perturbation.friction=0.6]}
  - {name: "mass ×0.7", factor: mass scale, level: 0.7, overrides: [stages.perturbation.mass_scale=0.7]}
  - {name: "mass ×1.3", factor: mass scale, level: 1.3, overrides: [stages.perturbation.mass_scale=1.3]}
  - {name: "CoM +5 cm", factor: "CoM offset [m]", level: 0.05, overrides: ["stages.perturbation.com_offset_m=[0.05, 0, 0]"]}
  - {name: "CoM +10 cm", factor: "CoM offset [m]", level: 0.10, overrides: ["stages.perturbation.com_offset_m=[0.10, 0, 0]"]}
  - {name: "depth noise 5 mm", factor: "depth noise [m]", level: 0.005, overrides: [stages.perception.depth_noise_std_m=0.005]}
  - {name: "depth noise 20 mm", factor: "depth noise [m]", level: 0.02, overrides: [stages.perception.depth_noise_std_m=0.02]}
  - {name: "camera pose 1 cm 1°", factor: "camera pose noise [cm, °]", level: 1, overrides: [stages.perception.camera_pose_noise_m=0.01, stages.perception.camera_pose_noise_deg=1.0]}
  - {name: "camera pose 3 cm 3°", factor: "camera pose noise [cm, °]", level: 3, overrides: [stages.perception.camera_pose_noise_m=0.03, stages.perception.camera_pose_noise_deg=3.0]}
