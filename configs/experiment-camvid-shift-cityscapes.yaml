# Domain shift as the "corruption": the CamVid-trained network of experiment-camvid.yaml
# and its rule weights (learned on CamVid train) on the Cityscapes sample frame (mmsegmentation's demo, gtFine labelIds), at 176 x 352, clean and under every corruption.
# Run experiment-camvid.yaml first; this one reuses its cache (the trained network and
# the rule weights; the same settings, so the same keys):
#   pslc experiment configs/experiment-camvid-shift-cityscapes.yaml -o runs/camvid-shift-cityscapes
# Relative paths are relative to this file.
name: camvid-shift-cityscapes
data:
  train:
    source: camvid
    path: ../../data/camvid
    count: null
    size: [176, 240]
    options: {split: train}
  test:
    source: cityscapes
    path: ../../shared/data/real/cityscapes_mmseg
    count: null
    size: [176, 352]
    options: {}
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
  predict_size: [176, 352]
rules:
  rules: camvid
  prior_rules: camvid-prior
scenes:
  features:
    background: [building, nature, sky]
runtime:
  num_threads: 1
  cache_dir: ../runs/camvid/cache
