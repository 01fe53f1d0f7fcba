"""Ice images for the frost corruption: procedural textures or a folder of photos.

The reference draws one of its first five photos (``frost1.png`` ...
``frost5.jpg``; the sixth is never chosen). By default pslc uses five
procedural ice textures of the same sizes (600x900, 315x560, 315x560,
350x527, 495x660), so the resolution-dependent rescaling and cropping behave
exactly as in the reference. Each texture is a fixed function of its index:
a bright, low-contrast base (frozen glass) with thin branching crystal needles,
tinted bluish-white like the photos (mean grey level 150-210).

With ``frost_dir``, the folder's images are used in sorted order; if it holds
the reference's six files, only the first five are drawn (as the reference does),
which gives exact parity with Michaelis et al.
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np

from pslc.diagnostics import Diagnostic
from pslc.errors import DataError

SIZES = ((600, 900), (315, 560), (315, 560), (350, 527), (495, 660))
"""(height, width) of the reference's five drawn frost photos."""
_TINTS = ((1.0, 0.93, 0.62), (1.0, 0.97, 0.95), (1.0, 0.98, 0.96), (1.0, 0.94, 0.86),
          (1.0, 0.93, 0.85))
"""BGR tints per texture (the photos range from cyan-blue to near white)."""
_REFERENCE_NAMES = ("frost1.png", "frost2.png", "frost3.png", "frost4.jpg", "frost5.jpg",
                    "frost6.jpg")
_EXTS = {".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff"}


@functools.lru_cache(maxsize=8)
def ice_texture(idx: int) -> np.ndarray:
    """Procedural ice texture ``idx`` (0..4) as BGR uint8 of ``SIZES[idx]``."""
    import cv2

    h, w = SIZES[idx]
    rng = np.random.RandomState(7919 + 31 * idx)
    base = rng.rand(h // 48 + 3, w // 48 + 3).astype(np.float32)
    base = cv2.resize(base, (w, h), interpolation=cv2.INTER_CUBIC)
    base = cv2.GaussianBlur(base, (0, 0), 6)
    cr = np.zeros((h, w), np.float32)
    n = int(h * w / 700)
    xs, ys = rng.uniform(0, w, n), rng.uniform(0, h, n)
    angs, lens = rng.uniform(0, 2 * np.pi, n), rng.gamma(2.0, 9.0, n) + 4
    vals = rng.uniform(0.25, 1.0, n)
    for x, y, a, ln, v in zip(xs, ys, angs, lens, vals):
        steps = max(2, int(ln / 3))
        turn = np.cumsum(rng.normal(0, 0.12, steps))
        px = x + np.cumsum(3 * np.cos(a + turn))
        py = y + np.cumsum(3 * np.sin(a + turn))
        pts = np.stack([px, py], axis=1).astype(np.int32)
        cv2.polylines(cr, [pts], False, float(v), 1, cv2.LINE_AA)
        for j in range(1, steps, 2):                       # side needles (fern-like)
            for side in (-1.0, 1.0):
                b = a + turn[j] + side * 1.0
                bl = ln * 0.25 * rng.uniform(0.4, 1.0)
                q = np.array([[px[j], py[j]], [px[j] + bl * np.cos(b), py[j] + bl * np.sin(b)]])
                cv2.polylines(cr, [q.astype(np.int32)], False, float(v) * 0.7, 1, cv2.LINE_AA)
    cr = cv2.GaussianBlur(cr, (0, 0), 0.8)
    fine = cv2.GaussianBlur(rng.rand(h, w).astype(np.float32), (0, 0), 1.2)
    val = 0.5 + 0.25 * base + 0.55 * np.clip(cr, 0, 1) + 0.12 * (fine - 0.5)
    tint = np.array(_TINTS[idx], np.float32)
    out = np.clip(val[..., None] * tint * 255.0, 0, 255)
    return out.astype(np.uint8)


def _folder_files(frost_dir: str | Path) -> list[Path]:
    d = Path(frost_dir)
    files = sorted(p for p in d.iterdir() if p.suffix.lower() in _EXTS) if d.is_dir() else []
    if not files:
        raise DataError(Diagnostic("PSL612", "frost folder holds no PNG or JPEG image"
                                   if d.is_dir() else "frost folder does not exist", path=str(d)))
    return files


def frost_choices(frost_dir: str | Path | None) -> int:
    """How many images the random draw chooses from (the reference: 5)."""
    if frost_dir is None:
        return len(SIZES)
    files = _folder_files(frost_dir)
    if tuple(p.name for p in files) == _REFERENCE_NAMES:
        return 5
    return len(files)


@functools.lru_cache(maxsize=16)
def _read(path: str) -> np.ndarray:
    import cv2

    try:
        img = cv2.imread(path, cv2.IMREAD_COLOR)
    except cv2.error:  # e.g. more pixels than OpenCV reads
        img = None
    if img is None:
        raise DataError(Diagnostic("PSL612", "cannot decode frost image", path=path))
    return img


def frost_image(idx: int, frost_dir: str | Path | None = None) -> np.ndarray:
    """Ice image ``idx`` as BGR uint8 (procedural, or the folder's ``idx``-th file)."""
    if frost_dir is None:
        return ice_texture(idx)
    return _read(str(_folder_files(frost_dir)[idx]))
