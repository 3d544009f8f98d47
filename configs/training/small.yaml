# LoGNet on the small training set, with the whole-view baseline: about 15 minutes on 2 CPU cores.
kind: training
name: small
dataset: configs/datasets/lognet_small.yaml
seed: 0
epochs: 8
batch_size: 32
learning_rate: 0.001
schedule: cosine
threads: 2
whole_view_baseline: true
