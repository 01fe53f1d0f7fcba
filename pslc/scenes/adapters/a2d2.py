"""A2D2 (Audi Autonomous Driving Dataset), camera_lidar_semantic subset.

Layouts found under the root (both are searched recursively):

* the data set's own: ``camera_lidar_semantic/<seq>/camera/cam_front_center/
  <seq>_camera_frontcenter_<n>.png`` with ``label/cam_front_center/
  <seq>_label_frontcenter_<n>.png`` and ``lidar/cam_front_center/
  <seq>_lidar_frontcenter_<n>.npz`` beside it;
* the flat sample: ``camera/<seq>_camera_frontcenter_<n>.png`` with
  ``label/<seq>_label_frontcenter_<n>.png``.

Labels are RGB; each colour is a key of ``class_list.json`` (found in the root or
its parents, else the project's copy). Intrinsics come from ``cams_lidars.json``
(else the project's copy of the front-centre camera).

Geometry: ``auto`` compares how label boundaries fall on image edges as stored
and after moving the label through the lens model (raw -> undistorted) and keeps
the better; see :mod:`pslc.scenes.adapters.register`.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Literal

import numpy as np

from pslc.scenes.adapters.register import (
    alignment_score,
    gradient_magnitude,
    lens_remap,
    shift_gain,
)
from pslc.scenes.classes import a2d2_colour_map, a2d2_name_map, colour_key, hex_to_rgb
from pslc.scenes.frame import Frame, Intrinsics
from pslc.scenes.imageio import (
    check_size,
    data_error,
    decode_colours,
    read_colour_label,
    read_image,
)

Geometry = Literal["auto", "raw", "undistorted", "undistorted-image"]

A2D2_CAMERA_HEIGHT_M = 1.736
"""Front-centre camera height over the road: RANSAC ground-plane fit to the A2D2
LiDAR sample (data-vision.md §5.3); the camera is 0.943 m above the vehicle
frame's origin, which sits about 0.75 m above the ground."""

# The front-centre camera of cams_lidars.json (facts, used when the file is absent).
_FRONT_CENTER = {
    "CamMatrixOriginal": [[1844.1774422790927, 0.0, 964.4299052386386],
                          [0.0, 1841.5212239377258, 679.5331911948183], [0.0, 0.0, 1.0]],
    "CamMatrix": [[1687.3369140625, 0.0, 965.4341405582381],
                  [0.0, 1783.428466796875, 684.4193604186803], [0.0, 0.0, 1.0]],
    "Distortion": [[-0.2611312587700434, 0.0, 0.0, 0.0, 0.0]],
    "Resolution": [1920, 1208],
}
_CAMERAS = {"frontcenter": "front_center", "frontleft": "front_left",
            "frontright": "front_right", "sideleft": "side_left", "sideright": "side_right",
            "rearcenter": "rear_center"}
REMAP_GAIN = 1.15
"""The lens-remapped label must align this much better to be chosen (frames
20180810142822 and 20181107132730: 1.7 and 1.5; the highway frames: about 1.0)."""
MISREGISTERED_GAIN = 1.05
"""A label that aligns better shifted by 2 or 4.5 % of the width than where it is is flagged."""


def _find_up(start: Path, name: str, levels: int = 4) -> Path | None:
    p = start.resolve()
    for _ in range(levels + 1):
        if (p / name).is_file():
            return p / name
        if p.parent == p:
            break
        p = p.parent
    return None


def _swap_dir(path: Path, old: str, new: str) -> Path:
    parts = list(path.parts)
    for i in range(len(parts) - 2, -1, -1):
        if parts[i] == old:
            parts[i] = new
            return Path(*parts)
    return path.parent / path.name


class A2D2Source:
    """Frames of an A2D2 camera_lidar_semantic tree (or the flat sample layout).

    Args:
        root: Directory to search for ``*_camera_*.png``.
        class_list: Path of ``class_list.json`` (default: searched, else built in).
        cams_lidars: Path of ``cams_lidars.json`` (default: searched, else built in).
        geometry: How label and image relate (see module doc).
        camera_height: Camera height over the ground in metres.
    """

    name = "a2d2"

    def __init__(self, root: str | Path, class_list: str | Path | None = None,
                 cams_lidars: str | Path | None = None, geometry: Geometry = "auto",
                 camera_height: float = A2D2_CAMERA_HEIGHT_M):
        self.root = Path(root)
        if not self.root.exists():
            raise data_error("PSL606", "A2D2 path does not exist", self.root)
        self.geometry = geometry
        self.camera_height = camera_height
        self._images = {p.stem: p for p in sorted(self.root.rglob("*_camera_*.png"))
                        if "label" not in p.parts}
        if not self._images:
            raise data_error("PSL606", "no A2D2 camera images (*_camera_*.png) found", self.root,
                             help="give the folder holding camera/ and label/, or "
                                  "camera_lidar_semantic/")
        self.class_list_path = Path(class_list) if class_list else _find_up(self.root,
                                                                           "class_list.json")
        self.cams_path = Path(cams_lidars) if cams_lidars else _find_up(self.root,
                                                                       "cams_lidars.json")
        self._colours = self._load_colours()
        self._cams = self._load_cams()

    # -- tables -----------------------------------------------------------------
    def _load_colours(self) -> dict[int, int]:
        if self.class_list_path is None:
            return a2d2_colour_map()
        try:
            table = json.loads(self.class_list_path.read_text(encoding="utf-8"))
        except (OSError, ValueError) as e:
            raise data_error("PSL601", f"cannot read class list: {e}", self.class_list_path)
        names = a2d2_name_map()
        out, unknown = {}, []
        for hx, name in table.items():
            if name not in names:
                unknown.append(name)
                continue
            out[int(colour_key(np.array(hex_to_rgb(hx))))] = names[name]
        if unknown:
            raise data_error("PSL602", f"class list names classes without a group13 mapping: "
                                       f"{', '.join(sorted(unknown)[:6])}", self.class_list_path)
        return out

    def _load_cams(self) -> dict:
        if self.cams_path is None:
            return {"front_center": _FRONT_CENTER}
        try:
            return json.loads(self.cams_path.read_text(encoding="utf-8"))["cameras"]
        except (OSError, ValueError, KeyError) as e:
            raise data_error("PSL609", f"cannot read cameras from sensor configuration: {e}",
                             self.cams_path)

    # -- SceneSource --------------------------------------------------------------
    def ids(self) -> list[str]:
        return list(self._images)

    def path_of(self, frame_id: str) -> str:
        return str(self._images[frame_id])

    def label_path(self, frame_id: str) -> Path:
        img = self._images[frame_id]
        return _swap_dir(img, "camera", "label").with_name(img.name.replace("_camera_", "_label_"))

    def lidar_path(self, frame_id: str) -> Path:
        img = self._images[frame_id]
        return _swap_dir(img, "camera", "lidar").with_name(
            img.name.replace("_camera_", "_lidar_")).with_suffix(".npz")

    def _camera(self, frame_id: str) -> dict:
        tag = frame_id.split("_camera_")[-1].split("_")[0] if "_camera_" in frame_id else ""
        name = _CAMERAS.get(tag, "front_center")
        cam = self._cams.get(name)
        if cam is None or "CamMatrix" not in cam:
            raise data_error("PSL609", f"sensor configuration has no camera {name!r} with a "
                                       "CamMatrix", self.cams_path)
        return cam

    def intrinsics(self, frame_id: str, shape: tuple[int, int], undistorted: bool) -> Intrinsics:
        cam = self._camera(frame_id)
        k1 = np.array(cam["CamMatrix"], np.float64)
        k0 = np.array(cam.get("CamMatrixOriginal", cam["CamMatrix"]), np.float64)
        dist = tuple(float(x) for x in np.ravel(cam.get("Distortion", [[0.0]])))
        w, h = cam.get("Resolution", [shape[1], shape[0]])
        rect = (k1[0, 0], k1[1, 1], k1[0, 2], k1[1, 2])
        if undistorted:
            intr = Intrinsics(*rect, int(w), int(h), self.camera_height)
        else:
            intr = Intrinsics(k0[0, 0], k0[1, 1], k0[0, 2], k0[1, 2], int(w), int(h),
                              self.camera_height, 0.0, dist, rect)
        if (h, w) != shape:
            intr = intr.scaled(*shape)
        return intr

    def load(self, frame_id: str) -> Frame:
        from pslc.scenes.lidar import load_a2d2_lidar

        img_path = self._images[frame_id]
        rgb = read_image(img_path)
        lab_path = self.label_path(frame_id)
        if not lab_path.is_file():
            raise data_error("PSL605", f"no label for this image (expected {lab_path})", img_path)
        lab_rgb = read_colour_label(lab_path)
        check_size(lab_rgb.shape, rgb.shape, lab_path, "label", img_path)
        labels = decode_colours(lab_rgb, self._colours, lab_path,
                                str(self.class_list_path or "the A2D2 class list"))
        labels, geometry, reg = self._register(frame_id, rgb, labels)
        intr = self.intrinsics(frame_id, rgb.shape[:2], geometry != "raw")
        meta = {"dataset": "a2d2", "geometry": geometry, "registration": reg,
                "paths": {"image": str(img_path), "label": str(lab_path)}}
        lidar = self.lidar_path(frame_id)
        if lidar.is_file():
            meta["lidar"] = load_a2d2_lidar(lidar)
            meta["paths"]["lidar"] = str(lidar)
        return Frame(frame_id, rgb, labels, intr, None, meta)

    def _register(self, frame_id: str, rgb: np.ndarray, labels: np.ndarray
                  ) -> tuple[np.ndarray, str, dict]:
        if self.geometry in ("raw", "undistorted"):
            return labels, self.geometry, {}
        raw = self.intrinsics(frame_id, labels.shape, undistorted=False)
        remapped = lens_remap(labels, raw.matrix, np.array(raw.distortion, np.float64),
                              np.array([[raw.pinhole[0], 0, raw.pinhole[2]],
                                        [0, raw.pinhole[1], raw.pinhole[3]], [0, 0, 1.0]]))
        if self.geometry == "undistorted-image":
            return remapped, "undistorted-image", {}
        grad = gradient_magnitude(rgb)
        s_same = alignment_score(grad, labels)
        s_remap = alignment_score(grad, remapped)
        use_remap = s_remap > REMAP_GAIN * s_same
        chosen = remapped if use_remap else labels
        gain = shift_gain(grad, chosen)
        reg = {"score_as_stored": round(s_same, 2), "score_lens_remapped": round(s_remap, 2),
               "shift_gain": round(gain, 3), "misregistered": bool(gain > MISREGISTERED_GAIN)}
        return chosen, ("undistorted-image" if use_remap else "raw"), reg
