"""PNG frames to a GIF (matplotlib's Pillow writer) and, where ffmpeg is installed, an MP4."""
from pathlib import Path


def _read(path):
    from matplotlib.image import imread
    img = imread(path)
    return img[:, :, :3] if img.ndim == 3 else img


def assemble(frames, out, *, fps=10) -> Path:
    """Write the PNGs ``frames`` (in order, equal sizes) as ``out`` (.gif or .mp4)."""
    from matplotlib import animation
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    frames, out = [Path(f) for f in frames], Path(out)
    if not frames:
        raise ValueError("no frames to assemble")
    first = _read(frames[0])
    height, width = first.shape[:2]
    dpi = 100
    fig = Figure(figsize=(width / dpi, height / dpi), dpi=dpi)
    FigureCanvasAgg(fig)
    ax = fig.add_axes((0, 0, 1, 1))
    ax.set_axis_off()
    image = ax.imshow(first, interpolation="nearest")
    if out.suffix.lower() == ".gif":
        writer = animation.PillowWriter(fps=fps)
    elif out.suffix.lower() == ".mp4":
        writer = animation.FFMpegWriter(fps=fps, codec="libx264", extra_args=["-pix_fmt", "yuv420p"])
    else:
        raise ValueError(f"movie must end in .gif or .mp4, got {out.name!r}")
    with writer.saving(fig, str(out), dpi):
        for path in frames:
            img = _read(path)
            if img.shape[:2] != (height, width):
                raise ValueError(f"{path}: size {img.shape[1]}x{img.shape[0]}, expected {width}x{height}")
            image.set_data(img)
            writer.grab_frame()
    return out


def ffmpeg_available() -> bool:
    from matplotlib import animation
    return animation.writers.is_available("ffmpeg")


def movies(frames, stem, *, fps=10) -> list:
    """``<stem>.gif`` always, ``<stem>.mp4`` too when ffmpeg is available; returns the paths."""
    stem = Path(stem)
    outs = [assemble(frames, stem.with_suffix(".gif"), fps=fps)]
    if ffmpeg_available():
        outs.append(assemble(frames, stem.with_suffix(".mp4"), fps=fps))
    return outs


def frame_count(path) -> int:
    """Frames in a GIF (through Pillow)."""
    from PIL import Image
    with Image.open(path) as im:
        return int(getattr(im, "n_frames", 1))

