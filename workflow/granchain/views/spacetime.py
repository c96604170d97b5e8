"""The space-time map: grain velocity over depth and time, in one picture.

Each depth's velocity is shown as a fraction of its own largest speed, so the
front stays visible however much it has decayed; depth is on a log axis where
the chain is long. Drawn over it is theory's leading front: the time at which
a signal crossing every contact at its local sound speed (Eq. 11's phase
speed; for an unloaded chain the solitary wave's speed at the impulse,
``model.travel``) reaches each depth.

The data are the probes' series (every run has them: dense in time, at the
probe grains, so every depth's peak is in them), or on request a kept
trajectory's frames (every grain, evenly in time, on a linear time axis).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .. import plots, record
from ..model import theory
from .frames import Frames, load, output_units, run_plan, units as unit_names

LONG_CHAIN = 200       # grains from which depth is drawn on a log axis
PROBES = record.RUN_FILES["probes"]


def theory_front(pl, depth: np.ndarray) -> np.ndarray:
    """Theory's arrival time of the leading front at each ``depth`` (grain
    numbers, interpolated between grains), in the run's output units
    (``model.travel.Travel``)."""
    arrivals = pl.travel.arrival_times()
    t = np.interp(np.asarray(depth, float) - pl.statics.first_grain, np.arange(len(arrivals)),
                  arrivals)
    return output_units(pl, t, "time")


def front_label(pl) -> str:
    """What the theory curve is: Eq. 11's sound-speed front where the local
    sound speed is the faster everywhere, else the front with the impulse's
    solitary wave where that runs ahead."""
    tr = pl.travel
    solitary = theory.solitary_speed(pl.statics.velocity, pl.scene.p, pl.statics.eta,
                                     pl.statics.mass)
    if np.all(tr.sound_speed >= solitary):
        return "leading front at the sound speed (Eq. 11)"
    if np.all(tr.sound_speed <= 0.0):
        return "leading front at the impulse's solitary-wave speed"
    return "leading front, theory: solitary wave, then sound (Eq. 11)"


def draw(time, grain, velocity, pl, units: dict, ax=None, title: str | None = None,
         log_time: bool = True):
    """The map of ``velocity`` (T, G) at ``time`` (T,) and ``grain`` (G,) on ``ax``
    (a new figure when None); returns the Axes. On a long chain depth is on a
    log axis, and time too with ``log_time`` (series dense in time, as the
    probes'; a trajectory's few frames are drawn on a linear one)."""
    if ax is None:
        ax = plots.figure((6.4, 4.6)).add_subplot()
    grain = np.asarray(grain)
    keep = grain >= 1                          # a striker (grain 0) has no depth on a log axis
    grain, velocity = grain[keep], np.asarray(velocity)[:, keep]
    scale = np.abs(velocity).max(axis=0)
    shown = velocity / np.where(scale > 0, scale, 1.0)
    logx = grain.max() >= LONG_CHAIN and grain.min() >= 1
    mesh = ax.pcolormesh(grain, time, shown, shading="nearest", cmap="RdBu_r", vmin=-1.0,
                         vmax=1.0, rasterized=True)
    depth = np.geomspace(max(grain.min(), 1), grain.max(), 200) if logx else \
        np.linspace(grain.min(), grain.max(), 200)
    front = theory_front(pl, depth)
    inside = front <= time.max()
    ax.plot(depth[inside], front[inside], "k--", lw=1.2, label=front_label(pl))
    logy = logx and log_time
    if logx:
        ax.set_xscale("log")
    if logy:                                   # then the front is near a straight line
        ax.set_yscale("log")
    lo, hi = grain.min(), grain.max()
    ax.set_xlim(*((lo, hi) if hi > lo else (lo - 0.5, hi + 0.5)))    # one probe: one column
    positive = time[time > 0]
    ax.set_ylim(positive.min() if logy and len(positive) else time.min(), time.max())
    ax.set_xlabel("depth h (grains from the top)")
    ax.set_ylabel(f"time t ({units['time']})")
    ax.figure.colorbar(mesh, ax=ax, label="v / max|v| at that depth (+ down)")
    sc = pl.scene
    ax.set_title(title or f"grain velocity: p = {sc.p:g}, {pl.statics.grains} grains",
                 fontsize="medium")
    ax.legend(loc="upper left", fontsize="small", framealpha=0.8)
    return ax


def from_frames(frames: Frames, ax=None):
    """The map of a run's frames (``views.frames``)."""
    return draw(frames.time, frames.grain, frames.velocity, frames.plan, frames.units, ax,
                title=f"grain velocity ({frames.source}): p = {frames.plan.scene.p:g}, "
                      f"{frames.plan.statics.grains} grains", log_time=False)


SOURCES = ("probes", "trajectory")


def from_folder(folder, ax=None, source: str = "probes"):
    """The map of the run in ``folder``: from its probes (dense in time, at
    log-spaced depths: every depth's peak is in them), or from the trajectory
    it kept (``source="trajectory"``: every grain, at its frames)."""
    folder = Path(folder).expanduser()
    if source not in SOURCES:
        from ..errors import InputError
        raise InputError("--frames", source, f"expected one of {', '.join(SOURCES)}")
    if source == "trajectory":
        return from_frames(load(folder, "trajectory"), ax)
    pl = run_plan(folder)
    try:
        with np.load(folder / PROBES) as z:
            time, grain, velocity = z["time"], z["grain"], z["velocity"]
    except (OSError, KeyError, ValueError) as exc:
        from ..errors import InputError
        raise InputError("DIR", str(folder), f"its {PROBES} does not read ({exc})") from None
    return draw(time, grain, velocity, pl, unit_names(pl), ax)
