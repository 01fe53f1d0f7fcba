# Domain shift as the "corruption": the CamVid-trained network of experiment-camvid.yaml
# and its rule weights (learned on CamVid train) on the 4 A2D2 sample frames (labels mapped through group13.json), at 176 x 280, clean and under every corruption.
# Run experiment-camvid.yaml first; this one reuses its cache (the trained network and
# the rule weights; the same settings, so the same keys):
#   pslc experiment configs/experiment-camvid-shift-a2d2.yaml -o runs/camvid-shift-a2d2
# Relative paths are relative to this file.
name: camvid-shift-a2d2
data:
  train:
    source: camvid
    path: ../../data/camvid
    count: null
    size: [176, 240]
    options: {split: train}
  test:
    source: a2d2
    path: ../../shared/data/real/a2d2
    count: null
    size: [176, 280]
    options: {geometry: auto}
  val:                                  # with train: the network's identity (its cache)
    source: camvid
    path: ../../data/camvid
    count: null
    size: [176, 240]
    options: {split: val}
network:
  source: train
  train:                                # = experiment-camvid.yaml: its trained network
    resumable: true
    max_steps: 4140
    input_size: [176, 240]
    crops: false
    width: 0.5
    lr: 2.0e-3
    batch_size: 8
    class_weight_c: 1.10
    seed: 0
  quality:
    object_classes: [ped, tr_sign]      # the network knows no separate traffic signal
  predict_size: [176, 280]
rules:
  rules: camvid
  prior_rules: camvid-prior
scenes:
  features:
    background: [building, nature, sky]
runtime:
  num_threads: 1
  cache_dir: ../runs/camvid/cache
