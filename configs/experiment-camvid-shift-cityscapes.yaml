# Domain shift as the "corruption": the CamVid-trained network of experiment-camvid.yaml
# and its rule weights (learned on CamVid train) on the Cityscapes sample frame (mmsegmentation's demo, gtFine labelIds), at 176 x 352, clean and under every corruption.
# Run experiment-camvid.yaml first; this one reuses its cache (network, weights):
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
network:
  source: checkpoint
  checkpoint: ../runs/camvid-net/best.pt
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
