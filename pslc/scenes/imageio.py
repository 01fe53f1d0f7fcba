"""Reading and writing images with clear errors (OpenCV is imported lazily)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pslc.diagnostics import Diagnostic
from pslc.errors import DataError


def data_error(code: str, message: str, path: str | Path | None, help: str | None = None,
               notes: tuple[str, ...] = ()) -> DataError:
    """A :class:`DataError` with one diagnostic about ``path``."""
    return DataError(Diagnostic(code, message, path=str(path) if path is not None else None,
                                help=help, notes=notes))


def _cv2():
    import cv2

    return cv2


def read_image(path: str | Path, what: str = "image") -> np.ndarray:
    """Read a colour image as uint8 RGB (H, W, 3).

    Raises:
        DataError: PSL601 if the file is missing or cannot be decoded.
    """
    arr = read_raw(path, what)
    if arr.dtype != np.uint8:
        raise data_error("PSL601", f"{what} must be 8-bit, found {arr.dtype}", path)
    if arr.ndim == 2:
        arr = np.repeat(arr[:, :, None], 3, axis=2)
    elif arr.shape[2] == 4:
        arr = arr[:, :, :3]
    elif arr.shape[2] != 3:
        raise data_error("PSL601", f"{what} has {arr.shape[2]} channels, expected 3", path)
    return np.ascontiguousarray(arr[:, :, ::-1]) if arr.ndim == 3 else arr


def read_raw(path: str | Path, what: str = "image") -> np.ndarray:
    """Read an image unchanged (grey, BGR(A), 8 or 16 bit) as OpenCV returns it."""
    cv2 = _cv2()
    p = Path(path)
    if not p.is_file():
        raise data_error("PSL601", f"{what} file not found", p)
    if p.stat().st_size == 0:
        raise data_error("PSL601", f"{what} file is empty", p)
    buf = np.fromfile(str(p), np.uint8)
    try:
        arr = cv2.imdecode(buf, cv2.IMREAD_UNCHANGED)
    except cv2.error as e:  # e.g. more pixels than CV_IO_MAX_IMAGE_PIXELS (2^30)
        big = "CV_IO_MAX_IMAGE_PIXELS" in str(e)
        raise data_error("PSL601", f"cannot decode {what}: " + (
            "it has more pixels than OpenCV reads (2^30)" if big else str(e).strip().splitlines()[-1][:200]), p,
            help="scale the image down (street frames are about 2 megapixels)" if big else
            "re-export the file as PNG or JPEG") from None
    if arr is None or arr.size == 0:
        raise data_error("PSL601", f"cannot decode {what} (not an image, or truncated)", p,
                         help="re-export the file as PNG or JPEG")
    return arr


def read_index(path: str | Path, what: str = "label") -> np.ndarray:
    """Read a single-channel index image (8 or 16 bit) as an integer array (H, W).

    A 3-channel image whose channels are equal is accepted as grey.
    """
    arr = read_raw(path, what)
    if arr.ndim == 3:
        if arr.shape[2] >= 3 and np.array_equal(arr[:, :, 0], arr[:, :, 1]) \
                and np.array_equal(arr[:, :, 1], arr[:, :, 2]):
            arr = arr[:, :, 0]
        else:
            raise data_error("PSL601", f"{what} is a colour image, expected a one-channel "
                                       "index image", path,
                             help="use a colour class map (label_format: colour) for RGB labels")
    return arr


def read_colour_label(path: str | Path, what: str = "label") -> np.ndarray:
    """Read a colour-coded label as uint8 RGB (H, W, 3)."""
    arr = read_raw(path, what)
    if arr.dtype != np.uint8 or arr.ndim != 3 or arr.shape[2] < 3:
        raise data_error("PSL601", f"{what} must be an 8-bit RGB image, found "
                                   f"{arr.dtype} with shape {arr.shape}", path)
    return np.ascontiguousarray(arr[:, :, 2::-1])


def check_size(shape: tuple[int, ...], ref: tuple[int, ...], path: str | Path, what: str,
               ref_path: str | Path | None = None) -> None:
    """Raise PSL603 if ``shape[:2] != ref[:2]``."""
    if tuple(shape[:2]) != tuple(ref[:2]):
        other = f" of {ref_path}" if ref_path is not None else ""
        raise data_error("PSL603", f"{what} is {shape[1]}x{shape[0]} but the image{other} is "
                                   f"{ref[1]}x{ref[0]} (width x height)", path,
                         help="labels, depth and predictions must have the image's size")


def encode_png(arr: np.ndarray) -> bytes:
    """The PNG bytes of an RGB (H, W, 3) uint8 or a grey uint8/uint16 array."""
    cv2 = _cv2()
    out = arr[:, :, ::-1] if arr.ndim == 3 else arr
    ok, buf = cv2.imencode(".png", np.ascontiguousarray(out), [cv2.IMWRITE_PNG_COMPRESSION, 3])
    if not ok:  # pragma: no cover - OpenCV failure
        raise ValueError("OpenCV could not encode the image as PNG")
    return buf.tobytes()


def write_png(path: str | Path, arr: np.ndarray) -> None:
    """Write an RGB (H, W, 3) uint8 or a grey uint8/uint16 array as PNG."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    np.frombuffer(encode_png(arr), dtype=np.uint8).tofile(str(p))


def decode_colours(rgb_label: np.ndarray, colour_map: dict[int, int], path: str | Path,
                   table_name: str) -> np.ndarray:
    """Map a colour label to group13 ids; PSL602 lists the unknown colours.

    Args:
        rgb_label: uint8 (H, W, 3) RGB label.
        colour_map: colour key (``r<<16|g<<8|b``) -> group13 id.
        path: the label file (for messages).
        table_name: the class table's name (for messages).
    """
    from pslc.scenes.classes import colour_key

    keys = colour_key(rgb_label).ravel()
    known = np.array(sorted(colour_map), np.int32)
    vals = np.array([colour_map[k] for k in known], np.uint8)
    pos = np.searchsorted(known, keys)
    pos = np.minimum(pos, len(known) - 1)
    ok = known[pos] == keys
    if not ok.all():
        bad_keys, first, counts = np.unique(keys[~ok], return_index=True, return_counts=True)
        flat_first = np.flatnonzero(~ok)[first]
        w = rgb_label.shape[1]
        order = np.argsort(-counts)
        parts = [f"#{int(k):06x} ({int(c)} px, first at x={int(i) % w} y={int(i) // w})"
                 for k, c, i in zip(bad_keys[order], counts[order], flat_first[order])]
        shown = ", ".join(parts[:5]) + (f", and {len(parts) - 5} more" if len(parts) > 5 else "")
        raise data_error("PSL602", f"{len(parts)} colour(s) of the label are not in "
                                   f"{table_name}: {shown}", path,
                         help="labels must hold exact class colours (save without resampling "
                              "or anti-aliasing), or give the matching class list")
    return vals[pos].reshape(rgb_label.shape[:2])
