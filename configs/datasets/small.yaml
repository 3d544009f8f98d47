# A seconds-sized dataset for tests and a first look: five families, one object each, two views.
kind: dataset
name: small
seed: 0
objects:
  families:
    table_rect: {count: 2}
    chair: {count: 1}
    stool: {count: 1}
    crate: {count: 1}
annotation:
  surface_samples: 1500
  max_grasps: 150
  pairs: 16
samples:
  views_per_object: 2
  samples_per_view: 8
  image_width: 320
  image_height: 240
shard_size: 16
