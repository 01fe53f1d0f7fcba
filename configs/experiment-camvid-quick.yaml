# The CamVid experiment in small (what CI runs, about 2 minutes on 2 cores): the 12-frame
# CamVid subset in shared/data/real/camvid (7 train, 1 val, 4 test frames), a quarter-width
# ERFNet trained inside the experiment as the full one is (resumable, validated on the
# val frame every epoch = every step here) on the 7 training frames for 8 steps (it
# learns almost nothing: the quality gate is off),
# every corruption at every severity. The full experiment is experiment-camvid.yaml.
#   pslc experiment configs/experiment-camvid-quick.yaml -o runs/camvid-quick
# Relative paths are relative to this file.
name: camvid-quick
data:
  train:
    source: camvid
    path: ../../shared/data/real/camvid
    count: null
    size: [176, 240]
    options: {split: train}
  test:
    source: camvid
    path: ../../shared/data/real/camvid
    count: null
    size: [176, 240]
    options: {split: test}
  val:
    source: camvid
    path: ../../shared/data/real/camvid
    count: null
    size: [176, 240]
    options: {split: val}
network:
  source: train
  train:
    resumable: true
    batch_size: 7
    input_size: [176, 240]
    crops: false
    width: 0.25
    max_steps: 8
  quality:                  # a pipeline test: its network is too small to pass the gate
    min_miou: null
    min_object_iou: null
rules:
  rules: camvid
  prior_rules: camvid-prior
learn:
  method: mle
  steps: 10
scenes:
  features:
    background: [building, nature, sky]
runtime:
  num_threads: 1
