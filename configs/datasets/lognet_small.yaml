# The training set of configs/training/small.yaml: five objects of every family, six views each
# (about 4.5k local samples, a few minutes on 2 cores).
kind: dataset
name: lognet_small
seed: 0
objects:
  families:
    table_rect: {count: 5}
    table_round: {count: 5}
    table_pedestal: {count: 5}
    table_trestle: {count: 5}
    chair: {count: 5}
    chair_slatted: {count: 5}
    armchair: {count: 5}
    bench: {count: 5}
    stool: {count: 5}
    desk: {count: 5}
    shelf: {count: 5}
    cabinet: {count: 5}
    crate: {count: 5}
samples:
  views_per_object: 6
  samples_per_view: 12

