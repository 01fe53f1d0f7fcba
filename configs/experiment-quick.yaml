# The quick preset (`pslc experiment --quick`): what CI runs, about a minute on 2 cores.
# Few scenes and a quarter-width network trained for 45 s, but every corruption at
# every severity. `pslc experiment FILE --quick` merges FILE over this preset.
# (tests/test_experiment.py checks that this file equals ExperimentConfig.quick().)
name: quick
data:
  train:
    source: generated
    path: null
    count: 40
    seed: 0
    size:
    - 256
    - 512
    options: {}
  test:
    source: generated
    path: null
    count: 6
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
    epochs: 30
    batch_size: 8
    lr: 0.002
    input_size:
    - 128
    - 256
    crops: true
    crops_per_frame: 2
    width: 0.25
    max_seconds: 45.0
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
  steps: 10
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
