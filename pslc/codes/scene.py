"""PSL6xx: scenes and images (data-set adapters, features, corruptions, generator)."""

from __future__ import annotations

from pslc.codes import Code, Severity

E, W = Severity.ERROR, Severity.WARNING

CODES = (
    Code("PSL601", "unreadable-image", E, "an image or label file cannot be read or decoded",
         what="Reports a camera image, label, depth or prediction file that is missing, empty, "
              "truncated, or not an image format OpenCV can decode, or that has the wrong "
              "number of channels or bit depth.",
         why="Every feature is measured on the pixels; a frame without them cannot be used.",
         example="pslc extract --dataset a2d2 data/ -o out/\n"
                 "error[PSL601]: cannot decode image (truncated PNG?)\n"
                 "  --> data/camera/x_camera_frontcenter_000001.png"),
    Code("PSL602", "unknown-label-colour", E, "a colour-coded label holds colours that no class has",
         what="Reports the colours of a colour-coded label (A2D2, generic colour labels) that are "
              "not keys of the class list, with their pixel counts and the first pixel of each.",
         why="A pixel whose class is unknown cannot be grouped into the 13 classes; silently "
             "treating it as void would hide a wrong class list or a resampled (blended) label.",
         example="error[PSL602]: 2 colours of the label are not in class_list.json: "
                 "#fe00fe (1204 px, first at x=10 y=700), ..."),
    Code("PSL603", "size-mismatch", E, "image, label, depth or prediction sizes differ",
         what="Reports a label (or depth map, or prediction) whose height and width differ from "
              "the camera image it belongs to.",
         why="Features pair each label pixel with the image pixel at the same place; different "
             "sizes mean the pair is wrong (a resized or cropped file)."),
    Code("PSL604", "unknown-label-id", E, "an index label holds ids that the class map lacks",
         what="Reports ids in an index label (Cityscapes, CamVid, generic, generated) that are not "
              "in the class table.",
         why="As for unknown colours: the grouping would be silently wrong."),
    Code("PSL605", "missing-label", E, "a camera image has no label file beside it",
         what="Reports a camera image whose label is not found where the data set's layout puts it.",
         why="Oracle objects come from the ground-truth label; a frame without one has no objects."),
    Code("PSL606", "no-frames", E, "no frames were found under the data set path",
         what="Reports a data-set path in which the adapter finds no image it recognises.",
         why="A wrong path or the wrong --dataset would otherwise produce an empty database."),
    Code("PSL607", "invalid-scene-config", E, "a scene, feature or generator configuration is invalid",
         what="Reports a configuration file (YAML or JSON) that does not parse, has unknown keys "
              "or values out of range, naming the key.",
         why="Every parameter is validated so that a typo cannot silently fall back to a default."),
    Code("PSL608", "output-not-empty", E, "the output directory exists and is not empty",
         what="Refuses to write into a non-empty output directory unless --force is given.",
         why="Mixing the files of two runs would give a database that no run produced."),
    Code("PSL609", "bad-intrinsics", E, "camera intrinsics or sensor configuration are invalid",
         what="Reports an intrinsics JSON or cams_lidars.json that lacks the camera matrix, or "
              "holds non-positive focal lengths.",
         why="Flat-ground depth and 3-D distances need a valid camera model."),
    Code("PSL610", "unknown-corruption", E, "unknown corruption name or severity out of 1..5",
         what="Reports a corruption that is not one of brightness, fog, frost, snow, or a "
              "severity outside 1..5, or an image smaller than 32x32.",
         why="Only these four corruptions of Michaelis et al. are implemented, as the paper used."),
    Code("PSL611", "missing-prediction", E, "a frame has no prediction file in the prediction folder",
         what="Reports a frame for which --segmentation DIR holds no <id>.png, <id>.npy or <id>.npz, "
              "or one whose class axis is not 13 classes.",
         why="Inference features must come from the network's prediction of that very frame."),
    Code("PSL612", "bad-frost-folder", E, "the frost photo folder holds no readable image",
         what="Reports a --frost-dir that does not exist or contains no PNG/JPEG image.",
         why="Frost blends an ice photo (or the procedural texture) into the image."),
    Code("PSL613", "bad-lidar", E, "a LiDAR point file is unreadable or lacks fields",
         what="Reports an A2D2 LiDAR .npz without the `row`, `col` and `depth` (or `points`) arrays.",
         why="LiDAR depth needs each point's image position and depth."),
    Code("PSL620", "frames-failed", W, "some frames failed and were skipped (--keep-going)",
         what="Summarises the frames that were skipped with --keep-going, one note per frame.",
         why="The database is complete for the other frames, but not for these."),
    Code("PSL621", "no-objects", W, "no pedestrian, traffic sign or traffic signal was found",
         what="Reports that the ground-truth labels of the whole run hold no object of the three "
              "classes above the minimum area.",
         why="The PSL program reasons about these objects only; an empty database infers nothing."),
    Code("PSL622", "label-misregistered", W, "a label does not line up with its image",
         what="Reports an A2D2 frame whose label edges fall on weak image edges in every tried "
              "geometry (as-is and lens-remapped), so colours measured under its masks are unreliable.",
         why="HASCOLOR reads the image under the label's masks; a shifted label reads the wrong pixels."),
)
