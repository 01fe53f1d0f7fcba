# The experiment on the real A2D2 sample frames (shared/data/real/a2d2: 4 front-centre
# frames with their semantic labels).
#
#   pslc experiment configs/experiment-a2d2.yaml -o runs/a2d2
#
# Four frames are far too few to train a segmentation network, so the network (and the
# rule weights) come from the default training split of generated street scenes, exactly
# as in the default experiment (with --quick: the quick preset's); only the test split is
# the real frames. The network has never seen a real image: expect its scores to be low.
# Frames are measured at a quarter of their resolution (302 x 480, about the pixel scale of
# the generated scenes the network was trained on), and the network predicts at that size.
# Relative paths are relative to this file.
name: a2d2
data:
  test:
    source: a2d2
    path: ../../shared/data/real/a2d2
    count: null
    size: [302, 480]
    options:
      geometry: auto
