# LoGNet on the paper-size dataset (752 objects x 10 views, ~89k samples; paper: 88,976).
# Uses a CUDA GPU when one is present (device: auto).
kind: training
name: paper
dataset: configs/datasets/paper.yaml
seed: 0
epochs: 60
batch_size: 64
learning_rate: 0.001
schedule: cosine
whole_view_baseline: true
