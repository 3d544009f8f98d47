# The training set of the packaged LoGNet (configs/training/ship.yaml): lognet_small's objects,
# views and crops, each sample teaching the visible grasp nearest its reference point.
kind: dataset
name: lognet_small_nearest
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
  target: nearest
