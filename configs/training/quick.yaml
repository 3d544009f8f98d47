# LoGNet for paper_quick: the pipeline end to end (dataset, both networks, evaluation) at a size
# that trains in about a minute on 2 cores. Its numbers say that the code runs, not how well
# LoGNet does: configs/training/small.yaml (paper.yaml's) and paper.yaml (GPU) for that.
kind: training
name: quick
dataset: configs/datasets/lognet_quick.yaml
seed: 0
epochs: 3
batch_size: 32
learning_rate: 0.001
schedule: cosine
threads: 2
whole_view_baseline: true
