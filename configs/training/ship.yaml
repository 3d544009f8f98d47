# The LoGNet that ships with the package (collabot/lognet/weights/lognet.pt, with lognet.json):
# what episodes with `stages.grasping.source: lognet` use unless they name a checkpoint. Trained on
# the paper-size dataset (configs/datasets/paper.yaml: 752 objects x 10 views, 62,221 training
# crops; built first, about 21 minutes on 2 cores); eight hypotheses scored and trained
# winner-takes-all, crops turned about the optical axis, 1024 points per crop; 6 epochs, about
# 18 minutes each on one CPU thread. Evaluated on 1340 random crops of the 226 test objects
# (the whole test split, 26,780 crops, would take hours to check on the true meshes). Its
# evaluation is reports/lognet/. The paper's network (one grasp, no augmentation) is
# configs/training/small.yaml, the paper tables' LoGNet section.
kind: training
name: ship
dataset: configs/datasets/paper.yaml
seed: 0
epochs: 6
batch_size: 32
learning_rate: 0.001
schedule: cosine
threads: 1
whole_view_baseline: false
points_per_crop: 1024
augment_rotation: true
eval_samples: 1340
model: {hypotheses: 8}
ship_dir: collabot/lognet/weights
