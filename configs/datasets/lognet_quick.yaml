# The training set of configs/training/quick.yaml (paper_quick's LoGNet section): one object of
# every family, three views each (a few hundred local samples, a couple of minutes on 2 cores).
kind: dataset
name: lognet_quick
seed: 0
objects:
  families:
    table_rect: {count: 1}
    table_round: {count: 1}
    table_pedestal: {count: 1}
    table_trestle: {count: 1}
    chair: {count: 1}
    chair_slatted: {count: 1}
    armchair: {count: 1}
    bench: {count: 1}
    stool: {count: 1}
    desk: {count: 1}
    shelf: {count: 1}
    cabinet: {count: 1}
    crate: {count: 1}
samples:
  views_per_object: 3
  samples_per_view: 12
