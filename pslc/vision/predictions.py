"""Read the predictions of any segmentation network from disk.

The PSL pipeline only needs, per image, a per-pixel class-probability map. This
module lets it use a network other than the built-in ERFNet: run that network
elsewhere, store one file per image in a folder, and read them back here.

File layout (one folder, files matched to images by file stem, optionally with a
fixed ``suffix`` after the stem, e.g. ``frame_0001_pred.npy`` for ``frame_0001.png``):

* ``<stem><suffix>.npy``: float array of probabilities in [0, 1], shape ``C×H×W`` or
  ``H×W×C`` (detected from where the class count is; pass ``layout`` when ``H`` or
  ``W`` equals ``C``). Any float dtype. Values are not renormalised.
* ``<stem><suffix>.png``: a label-map (index) PNG, 8- or 16-bit grey or palette,
  holding class ids ``0..C-1`` and ``255`` for void. It is turned into one-hot
  probabilities; void pixels get probability 0 for every class.

A stem with both a ``.npy`` and a ``.png`` file is an error (ambiguous).
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Literal

import numpy as np

__all__ = [
    "PREDICTION_SUFFIXES",
    "VOID",
    "PredictionError",
    "PredictionSource",
    "load_predictions",
    "load_probabilities",
    "one_hot",
    "read_label_png",
    "save_label_png",
    "save_probabilities",
]

VOID = 255
PREDICTION_SUFFIXES = (".npy", ".png")
_TOLERANCE = 1e-4

Layout = Literal["auto", "chw", "hwc"]


class PredictionError(ValueError):
    """A prediction file that is missing, ambiguous, or of the wrong shape or content."""


def one_hot(labels: np.ndarray, n_classes: int) -> np.ndarray:
    """One-hot probabilities of a label map.

    Args:
        labels: ``(H, W)`` integer class ids; ``255`` (void) pixels get all zeros.
        n_classes: Number of classes C.

    Returns:
        float32 ``(C, H, W)``.

    Raises:
        ValueError: If a label is neither a class id nor void.
    """
    labels = np.asarray(labels)
    bad = (labels != VOID) & ((labels < 0) | (labels >= n_classes))
    if bad.any():
        raise ValueError(
            f"label value {int(labels[bad].flat[0])} is neither a class id "
            f"0..{n_classes - 1} nor void {VOID}"
        )
    return (labels[None, :, :] == np.arange(n_classes)[:, None, None]).astype(np.float32)


def read_label_png(path: str | os.PathLike[str]) -> np.ndarray:
    """Read an index PNG as a label map (palette indices, not colours).

    Args:
        path: The PNG file.

    Returns:
        int64 ``(H, W)``.

    Raises:
        PredictionError: If the file cannot be read or is not single-channel.
    """
    p = Path(path)
    try:
        from PIL import Image
    except ImportError:  # pragma: no cover - Pillow ships with matplotlib
        Image = None
    if Image is not None:
        try:
            with Image.open(p) as im:
                if im.mode not in ("P", "L", "I", "I;16", "I;16B", "I;16L"):
                    raise PredictionError(
                        f"{p}: label PNG must be an index image (grey or palette), "
                        f"got mode {im.mode}"
                    )
                arr = np.array(im)
        except PredictionError:
            raise
        except (OSError, ValueError, SyntaxError) as exc:
            raise PredictionError(f"{p}: cannot read label PNG ({exc})") from None
    else:  # pragma: no cover
        import cv2

        arr = cv2.imread(str(p), cv2.IMREAD_UNCHANGED)
        if arr is None:
            raise PredictionError(f"{p}: cannot read label PNG")
        if arr.ndim != 2:
            raise PredictionError(f"{p}: label PNG must be single-channel (palette needs Pillow)")
    return arr.astype(np.int64)


def _to_chw(arr: np.ndarray, n_classes: int, layout: Layout, path: Path) -> np.ndarray:
    if arr.ndim != 3:
        raise PredictionError(
            f"{path}: probabilities must be 3-D (C×H×W or H×W×C), got shape {arr.shape}"
        )
    if layout == "auto":
        first, last = arr.shape[0] == n_classes, arr.shape[2] == n_classes
        if first and last:
            raise PredictionError(
                f"{path}: shape {arr.shape} is ambiguous for {n_classes} classes; "
                "pass layout='chw' or 'hwc'"
            )
        if not (first or last):
            raise PredictionError(
                f"{path}: shape {arr.shape} has no axis of {n_classes} classes "
                "(expected C×H×W or H×W×C)"
            )
        layout = "chw" if first else "hwc"
    if layout == "hwc":
        arr = np.moveaxis(arr, 2, 0)
    if arr.shape[0] != n_classes:
        raise PredictionError(
            f"{path}: {arr.shape[0]} classes in a {layout.upper()} array, expected {n_classes}"
        )
    return arr


def _load_npy(path: Path, n_classes: int, layout: Layout) -> np.ndarray:
    try:
        arr = np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError) as exc:
        raise PredictionError(f"{path}: cannot read .npy file ({exc})") from None
    if not np.issubdtype(arr.dtype, np.floating):
        raise PredictionError(f"{path}: probabilities must be floats, got dtype {arr.dtype}")
    arr = _to_chw(arr, n_classes, layout, path)
    if not np.isfinite(arr).all():
        raise PredictionError(f"{path}: probabilities contain NaN or infinity")
    lo, hi = float(arr.min()), float(arr.max())
    if lo < -_TOLERANCE or hi > 1 + _TOLERANCE:
        raise PredictionError(f"{path}: probabilities must lie in [0, 1], found [{lo:g}, {hi:g}]")
    return np.clip(arr, 0.0, 1.0).astype(np.float32)


def _resize(probs: np.ndarray, size: tuple[int, int], nearest: bool) -> np.ndarray:
    import cv2

    h, w = size
    interp = cv2.INTER_NEAREST if nearest else cv2.INTER_LINEAR
    out = np.empty((probs.shape[0], h, w), dtype=np.float32)
    for start in range(0, probs.shape[0], 4):  # cv2 resizes up to 4 channels reliably
        chunk = np.ascontiguousarray(np.moveaxis(probs[start : start + 4], 0, -1))
        res = cv2.resize(chunk, (w, h), interpolation=interp)
        out[start : start + 4] = np.moveaxis(res.reshape(h, w, -1), -1, 0)
    return out


def load_probabilities(
    path: str | os.PathLike[str],
    n_classes: int,
    size: tuple[int, int] | None = None,
    layout: Layout = "auto",
    resize: bool = False,
) -> np.ndarray:
    """Read one prediction file as class probabilities.

    Args:
        path: A ``.npy`` probability array or a label-map ``.png``.
        n_classes: Expected class count C.
        size: Expected (height, width), e.g. the image's; None accepts any size.
        layout: Axis order of a ``.npy`` file: "auto", "chw" or "hwc".
        resize: If the size differs from ``size``, resize (bilinear for
            probabilities, nearest for label maps) instead of raising.

    Returns:
        float32 ``(C, H, W)`` probabilities (one-hot for label maps).

    Raises:
        PredictionError: If the file is missing, unreadable, of the wrong shape or
            class count, holds values outside [0, 1] or unknown labels, or has the
            wrong size (without ``resize``).
    """
    p = Path(path)
    if not p.is_file():
        raise PredictionError(f"{p}: prediction file not found")
    suffix = p.suffix.lower()
    if suffix == ".npy":
        probs = _load_npy(p, n_classes, layout)
    elif suffix == ".png":
        labels = read_label_png(p)
        try:
            probs = one_hot(labels, n_classes)
        except ValueError as exc:
            raise PredictionError(f"{p}: {exc}") from None
    else:
        raise PredictionError(f"{p}: unsupported prediction file type (use .npy or .png)")
    if size is not None and tuple(probs.shape[1:]) != tuple(size):
        if not resize:
            raise PredictionError(
                f"{p}: prediction is {probs.shape[1]}×{probs.shape[2]} but the image is "
                f"{size[0]}×{size[1]} (pass resize=True to resize it)"
            )
        probs = _resize(probs, (int(size[0]), int(size[1])), nearest=suffix == ".png")
    return probs


class PredictionSource:
    """A folder of per-image prediction files, matched to images by file stem.

    Args:
        directory: The folder.
        n_classes: Class count C, or the class names (their count is used).
        suffix: Text after the image stem in prediction file names (e.g. "_pred").
        layout: Axis order of ``.npy`` files ("auto", "chw" or "hwc").
        resize: Resize predictions whose size differs from the image's.

    Raises:
        PredictionError: If the folder does not exist.
    """

    def __init__(
        self,
        directory: str | os.PathLike[str],
        n_classes: int | Sequence[str],
        suffix: str = "",
        layout: Layout = "auto",
        resize: bool = False,
    ):
        self.directory = Path(directory)
        if not self.directory.is_dir():
            raise PredictionError(f"{self.directory}: prediction folder not found")
        self.n_classes = n_classes if isinstance(n_classes, int) else len(n_classes)
        self.suffix = suffix
        self.layout: Layout = layout
        self.resize = resize
        self._files: dict[str, list[Path]] = {}
        for f in sorted(self.directory.iterdir()):
            if f.is_file() and f.suffix.lower() in PREDICTION_SUFFIXES:
                name = f.stem
                if suffix:
                    if not name.endswith(suffix):
                        continue
                    name = name[: -len(suffix)]
                self._files.setdefault(name, []).append(f)

    def stems(self) -> list[str]:
        """Image stems that have a prediction file, sorted."""
        return sorted(self._files)

    def path(self, image: str | os.PathLike[str]) -> Path:
        """The prediction file of an image.

        Args:
            image: An image path or bare stem (a path's suffix is dropped).

        Returns:
            The file.

        Raises:
            PredictionError: If there is none, or both a ``.npy`` and a ``.png``.
        """
        stem = _stem(image)
        files = self._files.get(stem)
        if not files:
            raise PredictionError(
                f"{self.directory}: no prediction for image {stem!r} "
                f"(expected {stem}{self.suffix}.npy or .png)"
            )
        if len(files) > 1:
            names = ", ".join(f.name for f in files)
            raise PredictionError(f"{self.directory}: several predictions for {stem!r}: {names}")
        return files[0]

    def probabilities(
        self, image: str | os.PathLike[str], size: tuple[int, int] | None = None
    ) -> np.ndarray:
        """Class probabilities ``(C, H, W)`` of one image (see :func:`load_probabilities`)."""
        return load_probabilities(self.path(image), self.n_classes, size, self.layout, self.resize)

    def missing(self, images: Iterable[str | os.PathLike[str]]) -> list[str]:
        """Stems of the given images that have no prediction file."""
        return [s for s in map(_stem, images) if s not in self._files]


_FILE_SUFFIXES = {".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".webp", ".npy", ".ppm"}


def _stem(image: str | os.PathLike[str]) -> str:
    """The stem of an image path; a bare stem (even one with dots) is kept whole."""
    p = Path(os.fspath(image))
    return p.stem if p.suffix.lower() in _FILE_SUFFIXES else p.name


def load_predictions(
    directory: str | os.PathLike[str],
    images: Iterable[str | os.PathLike[str]],
    n_classes: int | Sequence[str],
    sizes: Sequence[tuple[int, int]] | None = None,
    suffix: str = "",
    layout: Layout = "auto",
    resize: bool = False,
) -> dict[str, np.ndarray]:
    """Read the predictions of several images at once.

    Args:
        directory: The prediction folder.
        images: Image paths or stems.
        n_classes: Class count, or the class names.
        sizes: Per-image expected (height, width), same order as ``images``.
        suffix: Text after the stem in prediction file names.
        layout: Axis order of ``.npy`` files.
        resize: Resize predictions whose size differs.

    Returns:
        Stem → float32 ``(C, H, W)`` probabilities.

    Raises:
        PredictionError: If any image has no prediction (all missing stems are
            named), or any file is invalid.
    """
    source = PredictionSource(directory, n_classes, suffix, layout, resize)
    images = list(images)
    missing = source.missing(images)
    if missing:
        shown = ", ".join(missing[:10]) + (
            f" and {len(missing) - 10} more" if len(missing) > 10 else ""
        )
        raise PredictionError(
            f"{source.directory}: no prediction file for {len(missing)} image(s): {shown}"
        )
    if sizes is not None and len(sizes) != len(images):
        raise ValueError(f"{len(sizes)} sizes given for {len(images)} images")
    out: dict[str, np.ndarray] = {}
    for i, image in enumerate(images):
        out[_stem(image)] = source.probabilities(image, None if sizes is None else sizes[i])
    return out


def save_probabilities(
    path: str | os.PathLike[str], probs: np.ndarray, dtype: str = "float16"
) -> Path:
    """Store ``(C, H, W)`` probabilities as a ``.npy`` file in the adapter's layout.

    Args:
        path: Target ``.npy`` file.
        probs: Probabilities ``(C, H, W)`` in [0, 1].
        dtype: Stored float type ("float16" halves the disk use).

    Returns:
        The path written.
    """
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    arr = np.asarray(probs)
    if arr.ndim != 3:
        raise ValueError(f"probabilities must be (C, H, W), got shape {arr.shape}")
    np.save(p, arr.astype(dtype), allow_pickle=False)
    return p


def save_label_png(path: str | os.PathLike[str], labels: np.ndarray) -> Path:
    """Store an ``(H, W)`` label map (ids ≤ 255, 255 = void) as an 8-bit grey PNG.

    Args:
        path: Target ``.png`` file.
        labels: Class ids.

    Returns:
        The path written.
    """
    import cv2

    arr = np.asarray(labels)
    if arr.ndim != 2 or arr.size and (arr.min() < 0 or arr.max() > 255):
        raise ValueError("labels must be a 2-D array of values 0..255")
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(p), arr.astype(np.uint8)):
        raise ValueError(f"{p}: could not write PNG")
    return p
