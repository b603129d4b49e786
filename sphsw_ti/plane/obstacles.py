"""Obstacles in the plane: which particles are solid, from a mask function, an array or an
image. A solid particle holds no water; each pair of a fluid particle with a solid neighbour
is the pair with its mirror image across the face between them, as a wall's ghost gives it
(``PlaneSolver._wall_pair``): no mass flux, the wall's pressure, and at rest the 1D wall's
balance, so the lake at rest and the mass hold around obstacles.
"""
from pathlib import Path

import numpy as np

from ..validation import shown

MAX_IMAGE_PIXELS = 2 ** 24      # an obstacle image: 4096 x 4096 at most (read whole, as floats)
WHAT = ("a callable f(x, y) -> booleans, an array of booleans (or 0/1) of shape {shape}, or "
        "the path of an image (PNG: dark pixels are solid)")


def solid_mask(mask, X, Y, domain) -> np.ndarray:
    """``mask`` -> a boolean ``(nx, ny)`` array, True at solid particles.

    An image covers the domain (its top row at ``y1``, its left column at ``x0``); each
    particle takes the pixel it lies in, solid where the mean of its red, green and blue is
    below one half (of the image's range)."""
    what = WHAT.format(shape=X.shape)
    if isinstance(mask, (str, Path)):
        return _from_image(Path(mask), X, Y, domain)
    if callable(mask):
        try:
            mask = mask(X.copy(), Y.copy())
        except Exception as exc:       # the user's function: say which one failed
            raise ValueError(f"mask(x, y) raised {type(exc).__name__}: {exc}") from None
    try:
        arr = np.asarray(mask)
    except Exception:
        raise ValueError(f"mask must be {what}, got {shown(mask)}") from None
    if arr.dtype != bool:
        if arr.dtype.kind not in "iuf" or not np.all(np.isin(arr, (0, 1))):
            raise ValueError(f"mask must be {what}; got values other than booleans or 0/1")
        arr = arr.astype(bool)
    try:
        arr = np.broadcast_to(arr, X.shape).copy()
    except ValueError:
        raise ValueError(f"mask must be {what}, got shape {arr.shape}") from None
    if arr.all():
        raise ValueError("mask makes every particle solid: no water can be anywhere")
    return arr


def _from_image(path, X, Y, domain):
    from matplotlib import image
    from PIL import Image          # matplotlib's own reader: the size from the header alone
    if not path.is_file():
        raise ValueError(f"mask: no image file {str(path)!r}")
    try:
        with Image.open(path) as header:
            cols, rows = header.size
    except Exception as exc:
        raise ValueError(f"mask: {str(path)!r} is not an image matplotlib reads ({exc})") from None
    if cols * rows > MAX_IMAGE_PIXELS:
        raise ValueError(f"mask: {str(path)!r} has {cols} x {rows} pixels; an obstacle image "
                         f"may have at most {MAX_IMAGE_PIXELS} (4096 x 4096)")
    try:
        pixels = np.asarray(image.imread(path), dtype=np.float64)
    except Exception as exc:
        raise ValueError(f"mask: {str(path)!r} is not an image matplotlib reads ({exc})") from None
    if pixels.ndim == 3:
        pixels = pixels[..., :3].mean(axis=2)
    top = 255.0 if pixels.max() > 1.0 else 1.0
    rows, cols = pixels.shape
    (x0, x1), (y0, y1) = domain
    col = np.clip(((X - x0) / (x1 - x0) * cols).astype(int), 0, cols - 1)
    row = np.clip(((y1 - Y) / (y1 - y0) * rows).astype(int), 0, rows - 1)
    return solid_mask(pixels[row, col] < 0.5 * top, X, Y, domain)
