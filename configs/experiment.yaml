# The default experiment (`pslc experiment`, or `pslc experiment configs/experiment.yaml`):
# every key of its own with its default value; `learn` (pslc.learn.LearnConfig) and
# `scenes` (pslc.scenes.config.SceneConfig, docs/scenes.md) list only what differs from
# their defaults. A configuration file may hold any subset of the keys; the rest keep
# their defaults. See docs/experiment.md for every key.
# (tests/test_experiment.py checks that this file equals the built-in defaults.)
name: default
data:
  train:
    source: generated
    path: null
    count: 200
    seed: 0
    size:
    - 256
    - 512
    options: {}
  test:
    source: generated
    path: null
    count: 60
    seed: 1
    size:
    - 256
    - 512
    options: {}
network:
  source: train
  checkpoint: null
  predictions: null
  train:
    epochs: 60
    batch_size: 8
    lr: 0.002
    input_size:
    - 128
    - 256
    crops: true
    crops_per_frame: 2
    width: 0.5
    max_seconds: 330.0
    poly_by: budget
    class_weight_c: 1.02
    seed: 0
  batch_size: 8
  predict_size: null
rules:
  rules: paper
  prior_rules: prior
  learn: true
  prior_weight: 1.0
  prior_method: mean
learn:
  method: mle
scenes: {}
conditions:
  corruptions:
  - brightness
  - fog
  - frost
  - snow
  severities:
  - 1
  - 2
  - 3
  - 4
  - 5
  seed: 0
  frost_dir: null
figures:
  histograms:
  - clean
  - brightness-5
  bins: 20
  dpi: 90
runtime:
  device: auto
  num_threads: 1
  cache_dir: null
