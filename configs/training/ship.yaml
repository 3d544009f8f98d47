# The LoGNet that ships with the package (collabot/lognet/weights/lognet.pt, with lognet.json):
# what episodes with `stages.grasping.source: lognet` use unless they name a checkpoint. Eight
# hypotheses scored and trained winner-takes-all, nearest-grasp targets, crops turned about the
# optical axis, 1024 points per crop; about 20 minutes on 2 CPU cores. Its evaluation is
# reports/lognet/. The paper's network (one grasp, the source grasp's target, no augmentation) is
# configs/training/small.yaml, the paper tables' LoGNet section.
kind: training
name: ship
dataset: configs/datasets/lognet_small_nearest.yaml
seed: 0
epochs: 40
batch_size: 32
learning_rate: 0.001
schedule: cosine
threads: 2
whole_view_baseline: false
points_per_crop: 1024
augment_rotation: true
model: {hypotheses: 8}
ship_dir: collabot/lognet/weights
