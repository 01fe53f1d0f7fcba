# Domain shift as the "corruption": the CamVid-trained network of experiment-camvid.yaml
# and its rule weights (learned on CamVid train) on the 4 A2D2 sample frames (labels mapped through group13.json), at 176 x 280, clean and under every corruption.
# Run experiment-camvid.yaml first; this one reuses its cache (network, weights):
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
network:
  source: checkpoint
  checkpoint: ../runs/camvid-net/best.pt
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
