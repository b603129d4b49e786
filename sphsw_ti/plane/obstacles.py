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
    """``mask`` -> a boolean array of the shape of ``X``, True at solid particles.

    An image covers the domain (its top row at ``y1``, its left column at ``x0``); each
    particle takes the pixel it lies in, solid where the mean of its red, green and blue is
    below one half (of the image's range)."""
    what = WHAT.format(shape=X.shape)
    solid_at = mask_function(mask, domain)
    if solid_at is not None:
        return _checked(solid_at(X.copy(), Y.copy()), X.shape, what, whole=True)
    return _checked(mask, X.shape, what, whole=True)


def mask_function(mask, domain):
    """``mask`` as a function of points ``(x, y) -> booleans`` where it is one (a callable,
    or an image: the pixel each point lies in), else ``None`` (an array of the particles)."""
    if isinstance(mask, (str, Path)):
        return _image_function(Path(mask), domain)
    if not callable(mask):
        return None
    what = WHAT.format(shape="the points'")

    def solid_at(x, y):
        try:
            out = mask(x, y)
        except Exception as exc:       # the user's function: say which one failed
            raise ValueError(f"mask(x, y) raised {type(exc).__name__}: {exc}") from None
        return _checked(out, np.shape(x), what)

    return solid_at


def nearest_particle_function(points, solid):
    """A mask known at the particles only (an array) as a function of points: each point
    takes its nearest particle's (``scipy.spatial.cKDTree``)."""
    from scipy.spatial import cKDTree
    tree = cKDTree(points)

    def solid_at(x, y):
        return solid[tree.query(np.column_stack([x, y]))[1]]

    return solid_at


def _checked(values, shape, what, whole=False):
    try:
        arr = np.asarray(values)
    except Exception:
        raise ValueError(f"mask must be {what}, got {shown(values)}") from None
    if arr.dtype != bool:
        if arr.dtype.kind not in "iuf" or not np.all(np.isin(arr, (0, 1))):
            raise ValueError(f"mask must be {what}; got values other than booleans or 0/1")
        arr = arr.astype(bool)
    try:
        arr = np.broadcast_to(arr, shape).copy()
    except ValueError:
        raise ValueError(f"mask must be {what}, got shape {arr.shape}") from None
    if whole and arr.all():
        raise ValueError("mask makes every particle solid: no water can be anywhere")
    return arr


def _image_function(path, domain):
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
    dark = pixels < 0.5 * (255.0 if pixels.max() > 1.0 else 1.0)
    rows, cols = pixels.shape
    (x0, x1), (y0, y1) = domain

    def solid_at(x, y):
        col = np.clip(((x - x0) / (x1 - x0) * cols).astype(int), 0, cols - 1)
        row = np.clip(((y1 - y) / (y1 - y0) * rows).astype(int), 0, rows - 1)
        return dark[row, col]

    return solid_at
