"""Brightness, fog, frost and snow at severities 1-5 (Michaelis et al. 2019).

The formulas, constants and random draws follow ``imagecorruptions`` 1.1.2
(data-vision.md §4), which no longer runs on NumPy 2. Randomness comes from a
local ``numpy.random.RandomState(seed)`` drawn in the reference's order, so
``corrupt(x, name, k, seed=s)`` equals the reference run right after
``np.random.seed(s)`` (frost: with the same ice photos). Results are cast to
uint8 by truncation, as the reference's wrapper does.

Frost blends an ice texture: by default one of five procedurally generated
textures (:mod:`pslc.scenes.frost`, sized like the reference's five photos, so
that the resolution-dependent scaling behaves the same), or photos from a
folder (``frost_dir``).
"""

from __future__ import annotations

import math

import numpy as np

from pslc.diagnostics import Diagnostic
from pslc.errors import DataError

CORRUPTIONS = ("brightness", "fog", "frost", "snow")

_BRIGHTNESS = (0.1, 0.2, 0.3, 0.4, 0.5)
_FOG = ((1.5, 2.0), (2.0, 2.0), (2.5, 1.7), (2.5, 1.5), (3.0, 1.4))
_FROST = ((1.0, 0.4), (0.8, 0.6), (0.7, 0.7), (0.65, 0.7), (0.6, 0.75))
_SNOW = ((0.1, 0.3, 3, 0.5, 10, 4, 0.8), (0.2, 0.3, 2, 0.5, 12, 4, 0.7),
         (0.55, 0.3, 4, 0.9, 12, 8, 0.7), (0.55, 0.3, 4.5, 0.85, 12, 8, 0.65),
         (0.55, 0.3, 2.5, 0.85, 12, 12, 0.55))


def brightness(x: np.ndarray, severity: int, rng: np.random.RandomState | None = None
               ) -> np.ndarray:
    """V <- clip(V + c) in HSV, as a scaling of RGB (exact up to float rounding).

    With hue and saturation fixed, HSV -> RGB is linear in V, so raising V from
    ``v`` to ``v'`` multiplies the pixel by ``v'/v``; black pixels (S = 0)
    become grey ``v'``. This avoids two HSV conversions (20x faster).
    """
    c = _BRIGHTNESS[severity - 1]
    x = np.asarray(x, np.float64) / 255.0
    v = x.max(axis=2, keepdims=True)
    v2 = np.clip(v + c, 0.0, 1.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.where(v > 0, x * (v2 / v), v2)
    return np.clip(out, 0, 1) * 255


def plasma_fractal(mapsize: int, wibbledecay: float, rng: np.random.RandomState) -> np.ndarray:
    """Diamond-square height map on a periodic ``mapsize`` grid, scaled to [0, 1]."""
    assert mapsize & (mapsize - 1) == 0
    a = np.empty((mapsize, mapsize), np.float64)
    a[0, 0] = 0
    step = mapsize
    wibble = 100.0

    def wibbled(arr: np.ndarray) -> np.ndarray:
        return arr / 4 + wibble * rng.uniform(-wibble, wibble, arr.shape)

    while step >= 2:
        half = step // 2
        corner = a[0:mapsize:step, 0:mapsize:step]
        acc = corner + np.roll(corner, shift=-1, axis=0)
        acc += np.roll(acc, shift=-1, axis=1)
        a[half:mapsize:step, half:mapsize:step] = wibbled(acc)
        dr = a[half:mapsize:step, half:mapsize:step]
        ul = a[0:mapsize:step, 0:mapsize:step]
        lt = (dr + np.roll(dr, 1, axis=0)) + (ul + np.roll(ul, -1, axis=1))
        a[0:mapsize:step, half:mapsize:step] = wibbled(lt)
        tt = (dr + np.roll(dr, 1, axis=1)) + (ul + np.roll(ul, -1, axis=0))
        a[half:mapsize:step, 0:mapsize:step] = wibbled(tt)
        step //= 2
        wibble /= wibbledecay
    a -= a.min()
    return a / a.max()


def fog(x: np.ndarray, severity: int, rng: np.random.RandomState) -> np.ndarray:
    """Add a plasma-fractal fog and rescale by ``max / (max + a)``."""
    a, d = _FOG[severity - 1]
    h, w = x.shape[:2]
    side = int(max(x.shape))
    size = 1 if side == 0 else 2 ** (side - 1).bit_length()
    x = np.asarray(x, np.float64) / 255.0
    m = x.max()
    x += a * plasma_fractal(size, d, rng)[:h, :w][..., None]
    return np.clip(x * m / (m + a), 0, 1) * 255


def frost(x: np.ndarray, severity: int, rng: np.random.RandomState,
          frost_dir: str | None = None) -> np.ndarray:
    """Blend a randomly chosen, rescaled and cropped ice image: ``a x + b F``."""
    import cv2

    from pslc.scenes.frost import frost_choices, frost_image

    a, b = _FROST[severity - 1]
    idx = rng.randint(frost_choices(frost_dir))
    fr = frost_image(idx, frost_dir)                      # BGR uint8
    fh, fw = fr.shape[:2]
    h, w = x.shape[:2]
    if fh >= h and fw >= w:
        s = 1.0
    elif fh < h and fw >= w:
        s = h / fh
    elif fh >= h and fw < w:
        s = w / fw
    else:
        s = max(h / fh, w / fw)
    s *= 1.1
    size = (int(np.ceil(fw * s)), int(np.ceil(fh * s)))
    fr = cv2.resize(fr, dsize=size, interpolation=cv2.INTER_CUBIC)
    top, left = rng.randint(0, fr.shape[0] - h), rng.randint(0, fr.shape[1] - w)
    crop = fr[top:top + h, left:left + w][..., [2, 1, 0]]
    return np.clip(a * np.asarray(x) + b * crop, 0, 255)


def _clipped_zoom(img: np.ndarray, z: float) -> np.ndarray:
    from scipy.ndimage import zoom

    c0 = int(np.ceil(img.shape[0] / float(z)))
    t0 = (img.shape[0] - c0) // 2
    c1 = int(np.ceil(img.shape[1] / float(z)))
    t1 = (img.shape[1] - c1) // 2
    return zoom(img[t0:t0 + c0, t1:t1 + c1], (z, z, 1), order=1)


def _shift(image: np.ndarray, dx: int, dy: int) -> np.ndarray:
    """Shift with edge replication (the reference's ``shift``)."""
    if dx < 0:
        out = np.roll(image, shift=image.shape[1] + dx, axis=1)
        out[:, dx:] = out[:, dx - 1:dx]
    elif dx > 0:
        out = np.roll(image, shift=dx, axis=1)
        out[:, :dx] = out[:, dx:dx + 1]
    else:
        out = image
    if dy < 0:
        out = np.roll(out, shift=image.shape[0] + dy, axis=0)
        out[dy:, :] = out[dy - 1:dy, :]
    elif dy > 0:
        out = np.roll(out, shift=dy, axis=0)
        out[:dy, :] = out[dy:dy + 1, :]
    return out


def _motion_blur(x: np.ndarray, radius: int, sigma: float, angle: float) -> np.ndarray:
    width = radius * 2 + 1
    k = np.exp(-np.arange(width) ** 2 / (2 * sigma ** 2)) / (np.sqrt(2 * np.pi) * sigma)
    k = k / np.sum(k)
    point = (width * np.sin(np.deg2rad(angle)), width * np.cos(np.deg2rad(angle)))
    hyp = math.hypot(point[0], point[1])
    blurred = np.zeros_like(x, dtype=np.float32)
    for i in range(width):
        dy = -math.ceil(((i * point[0]) / hyp) - 0.5)
        dx = -math.ceil(((i * point[1]) / hyp) - 0.5)
        if abs(dy) >= x.shape[0] or abs(dx) >= x.shape[1]:
            break
        blurred = blurred + k[i] * _shift(x, dx, dy)
    return blurred


def snow(x: np.ndarray, severity: int, rng: np.random.RandomState) -> np.ndarray:
    """Zoomed, thresholded, motion-blurred snow plus a whitened scene."""
    import cv2

    mu, sd, z, t, r, s, b = _SNOW[severity - 1]
    x = np.asarray(x, np.float32) / 255.0
    layer = rng.normal(size=x.shape[:2], loc=mu, scale=sd)
    layer = _clipped_zoom(layer[..., np.newaxis], z)
    layer[layer < t] = 0
    layer = np.clip(layer.squeeze(), 0, 1)
    layer = _motion_blur(layer, radius=r, sigma=s, angle=rng.uniform(-135, -45))
    layer = np.round(layer * 255).astype(np.uint8) / 255.0
    layer = layer[..., np.newaxis][:x.shape[0], :x.shape[1], :]
    grey = cv2.cvtColor(x, cv2.COLOR_RGB2GRAY).reshape(x.shape[0], x.shape[1], 1)
    x = b * x + (1 - b) * np.maximum(x, grey * 1.5 + 0.5)
    return np.clip(x + layer + np.rot90(layer, k=2), 0, 1) * 255


def _error(message: str, path: str | None = None) -> DataError:
    return DataError(Diagnostic("PSL610", message, path=path))


def corrupt(image: np.ndarray, name: str, severity: int, seed: int = 0,
            frost_dir: str | None = None, path: str | None = None) -> np.ndarray:
    """Corrupt an RGB uint8 image.

    Args:
        image: uint8 (H, W, 3) RGB or (H, W) grey; both sides at least 32.
        name: ``brightness``, ``fog``, ``frost`` or ``snow``.
        severity: 1 (weakest) to 5.
        seed: Seed of the random draws (bit-for-bit reproducible).
        frost_dir: Folder of ice photos for frost (default: procedural textures).
        path: The image's file, for messages.

    Returns:
        uint8 (H, W, 3) RGB.

    Raises:
        DataError: PSL610 for an unknown name, a severity outside 1..5 or a small image.
    """
    if name not in CORRUPTIONS:
        raise _error(f"unknown corruption {name!r} (one of {', '.join(CORRUPTIONS)})", path)
    if not isinstance(severity, (int, np.integer)) or not 1 <= int(severity) <= 5:
        raise _error(f"severity must be an integer in 1..5, got {severity!r}", path)
    img = np.asarray(image)
    if img.dtype != np.uint8:
        raise _error(f"image must be uint8, got {img.dtype}", path)
    if img.ndim == 2:
        img = np.stack((img,) * 3, axis=-1)
    if img.ndim != 3 or img.shape[2] != 3:
        raise _error(f"image must be H x W x 3, got shape {img.shape}", path)
    if img.shape[0] < 32 or img.shape[1] < 32:
        raise _error(f"image is {img.shape[1]}x{img.shape[0]}; corruptions need at least "
                     "32x32", path)
    rng = np.random.RandomState(seed & 0xFFFFFFFF)
    sev = int(severity)
    if name == "brightness":
        out = brightness(img, sev)
    elif name == "fog":
        out = fog(img, sev, rng)
    elif name == "frost":
        out = frost(img, sev, rng, frost_dir)
    else:
        out = snow(img, sev, rng)
    return np.uint8(out)
