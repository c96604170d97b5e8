"""Animations of a run: the chain's grain velocities (or displacements) over
depth, frame by frame, with the time and the leading front's depth on each.

Frames are the run's trajectory where it kept one, else its snapshots
(``views.frames``). Snapshots, log-spaced in time, are drawn over log depth
on a long chain, where the front then moves evenly from frame to frame; a
trajectory's frames, evenly spaced in time, over linear depth. Each frame shows the quantity as a fraction of that frame's
largest value, named in its title, so that a front that has decayed a hundred
times is as readable as the first; the axes are drawn once and each frame only
redraws the curve, the two fronts and the title (Agg's blitting).

A GIF is written through Pillow; an MP4 through ffmpeg, the one on PATH or
the one the ``imageio-ffmpeg`` package ships (``granchain[mp4]``), and only
where one is found: else a clear error says so. The file is written whole
(``store.new_file``): an animation cut short is never left under its name.
Figures are matplotlib ``Figure`` objects on an Agg canvas: nothing here
touches pyplot, the backend or rcParams.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import numpy as np

from .. import plots, store
from ..errors import InputError
from .frames import TRAJECTORY, UNIT_KEYS, Frames, load, target
from .spacetime import LONG_CHAIN, front_label, theory_front

FORMATS = (".gif", ".mp4")
FPS = 10
SIZE = (800, 450)          # pixels
DPI = 100
MIN_PIXELS, MAX_PIXELS = 160, 4000
COLORS = 64                # a GIF's palette: a few lines and text on white


def parse_size(text: str) -> tuple[int, int]:
    """``WIDTHxHEIGHT`` in pixels, e.g. ``800x450``; even sides (an MP4's need)."""
    m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", str(text))
    if not m:
        raise InputError("--size", text, "expected WIDTHxHEIGHT in pixels, e.g. 800x450")
    size = int(m.group(1)), int(m.group(2))
    if not all(MIN_PIXELS <= x <= MAX_PIXELS and x % 2 == 0 for x in size):
        raise InputError("--size", text, f"expected even sides from {MIN_PIXELS} to "
                                         f"{MAX_PIXELS} pixels")
    return size


def ffmpeg() -> str | None:
    """The ffmpeg to encode an MP4 with: on PATH, else imageio-ffmpeg's; None if neither."""
    found = shutil.which("ffmpeg")
    if found:
        return found
    try:
        import imageio_ffmpeg
        return imageio_ffmpeg.get_ffmpeg_exe()
    except (ImportError, RuntimeError):
        return None


def check(out: Path, fps: float) -> None:
    """Refuse, on one line, an animation that cannot be written: its format,
    its rate, or an MP4 where no ffmpeg is found."""
    suffix = Path(out).suffix.lower()
    if suffix not in FORMATS:
        raise InputError("--out", str(out), f"expected a file ending in {' or '.join(FORMATS)}")
    if isinstance(fps, bool) or not isinstance(fps, (int, float)) or not 0 < fps <= 60:
        raise InputError("--fps", fps, "expected a frame rate above 0, at most 60")
    if suffix == ".mp4" and ffmpeg() is None:
        raise InputError("--out", str(out), "an MP4 needs ffmpeg, found neither on PATH nor "
                                            "from imageio-ffmpeg (pip install 'granchain[mp4]'); "
                                            "or write a .gif")


def render(frames: Frames, quantity: str = "velocity", size=SIZE):
    """Each frame as an RGBA array (H, W, 4), one after the other."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    values = frames.quantity(quantity)
    grain = frames.grain
    # the snapshots are log-spaced in time: on log depth the front moves evenly; a
    # trajectory's frames are evenly spaced in time, and drawn on linear depth
    long = grain.max() >= LONG_CHAIN and frames.source != TRAJECTORY
    keep = grain >= 1 if long else np.ones(len(grain), bool)   # a striker has no log depth
    depth, values = grain[keep], values[:, keep]
    fronts = frames.front_depth()
    theory_t = theory_front(frames.plan, depth)
    peaks = np.abs(values).max(axis=1)
    fig = plots.figure((size[0] / DPI, size[1] / DPI))
    fig.set_dpi(DPI)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    if long:
        ax.set_xscale("log")
    lo, hi = depth.min(), depth.max()
    ax.set_xlim(*((lo, hi) if hi > lo else (lo - 0.5, hi + 0.5)))   # one grain
    ax.set_ylim(-1.15, 1.15)
    ax.axhline(0.0, color="0.85", lw=0.6)
    ax.set_xlabel("depth h (grains from the top)")
    name = "grain velocity v" if quantity == "velocity" else "grain displacement u"
    ax.set_ylabel(f"{name[-1]} / the frame's largest |{name[-1]}| (+ down)")
    line, = ax.plot(depth, np.zeros(len(depth)), lw=1.0, color="C0", animated=True)
    measured = ax.axvline(depth[0], color="0.45", lw=0.9, animated=True,
                          label="leading front (1 % of the frame's peak speed)")
    predicted = ax.axvline(depth[0], color="k", ls="--", lw=0.9, animated=True,
                           label="theory: " + front_label(frames.plan))
    ax.legend(loc="lower left", fontsize="x-small", framealpha=0.85)
    title = ax.set_title(" ", fontsize="medium", animated=True)
    fig.set_layout_engine("none")           # laid out once, below, with a title in place
    title.set_text(f"t = 0.0000 {frames.units['time']}   front at h = {int(depth.max())}   "
                   f"({name}, peak 0.000 {frames.units[UNIT_KEYS[quantity]]})")
    fig.tight_layout()
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)
    unit, tunit = frames.units[UNIT_KEYS[quantity]], frames.units["time"]
    for k in range(frames.count):
        top = peaks[k]
        line.set_ydata(values[k] / top if top > 0 else values[k])
        t = frames.time[k]
        reached = depth[theory_t <= t]
        predicted.set_xdata([reached.max() if len(reached) else depth[0]] * 2)
        f = fronts[k]
        measured.set_xdata([f if np.isfinite(f) else depth[0]] * 2)
        where = f"front at h = {f:.0f}" if np.isfinite(f) else "at rest"
        title.set_text(f"t = {t:.4g} {tunit}   {where}   ({name}, peak {top:.3g} {unit})")
        canvas.restore_region(background)
        for artist in (line, measured, predicted, title):
            fig.draw_artist(artist)
        yield np.asarray(canvas.buffer_rgba()).copy()


def _gif(images, path: Path, fps: float) -> int:
    from PIL import Image
    pictures = [Image.fromarray(a[..., :3]).quantize(COLORS, method=Image.Quantize.FASTOCTREE)
                for a in images]
    pictures[0].save(path, format="GIF", save_all=True, append_images=pictures[1:],
                     duration=round(1000.0 / fps), loop=0)
    return len(pictures)


def _mp4(images, path: Path, fps: float, size) -> int:
    exe = ffmpeg()
    command = [exe, "-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgba",
               "-s", f"{size[0]}x{size[1]}", "-r", f"{fps:g}", "-i", "-", "-an",
               "-vcodec", "libx264", "-pix_fmt", "yuv420p", "-f", "mp4", str(path)]
    count = 0
    with subprocess.Popen(command, stdin=subprocess.PIPE, stderr=subprocess.PIPE) as proc:
        try:
            for a in images:
                proc.stdin.write(a.tobytes())
                count += 1
        except BrokenPipeError:
            pass
        finally:
            proc.stdin.close()
        err = proc.stderr.read().decode(errors="replace").strip()
    if proc.returncode:
        raise OSError(f"ffmpeg failed ({proc.returncode}): {err.splitlines()[-1] if err else ''}")
    return count


def write(frames: Frames, out, quantity: str = "velocity", fps: float = FPS, size=SIZE,
          progress=lambda msg: None) -> Path:
    """The animation of ``frames`` into ``out`` (.gif or .mp4), written whole; returns its path."""
    out = target(out)
    check(out, fps)
    if frames.count < 2:
        raise InputError("DIR", frames.source, f"holds {frames.count} frame(s); an animation needs two")
    step = max(1, frames.count // 10)

    def images():
        for k, image in enumerate(render(frames, quantity, size)):
            if (k + 1) % step == 0 or k + 1 == frames.count:
                progress(f"frame {k + 1} of {frames.count}")
            yield image
    with store.new_file(out, suffix=f".tmp{out.suffix}") as tmp:
        if out.suffix.lower() == ".gif":
            _gif(images(), tmp, fps)
        else:
            _mp4(images(), tmp, fps, size)
    return out


def animate(folder, out, quantity: str = "velocity", fps: float = FPS, size=SIZE,
            source: str = "auto", progress=lambda msg: None) -> Path:
    """The animation of the run in ``folder`` (its trajectory where it kept one,
    else its snapshots; ``source`` picks) into ``out``; returns its path."""
    return write(load(folder, source), out, quantity, fps, size, progress)
