"""``granchain animate``, ``plot`` and ``export``: what people look at and
share, made from a run folder (``views``)."""

from __future__ import annotations

from pathlib import Path

from .options import number_option, progress_printer


def _folder(p):
    p.add_argument("folder", metavar="DIR", help="a run folder (granchain run's --out)")
    p.add_argument("--frames", default="auto", choices=("auto", "trajectory", "snapshots"),
                   help="the run's trajectory (kept with --trajectory) or its snapshots "
                        "(default: the trajectory where the run kept one)")


# -- animate ------------------------------------------------------------------------

def animate_options(p):
    from ..views import animation
    _folder(p)
    p.add_argument("--out", required=True, help="the animation: a .gif (Pillow), or a .mp4 "
                                                "where ffmpeg is on PATH")
    p.add_argument("--quantity", default="velocity", choices=("velocity", "displacement"),
                   help="what each frame shows over depth (default velocity)")
    p.add_argument("--fps", type=number_option, default=animation.FPS,
                   help=f"frames per second (default {animation.FPS})")
    p.add_argument("--size", default="x".join(map(str, animation.SIZE)), metavar="WxH",
                   help="picture size in pixels (default %(default)s)")


def animate_prepare(args):
    from ..views import animation, frames
    size = animation.parse_size(args.size)
    out = frames.target(args.out, run=args.folder)
    animation.check(out, args.fps)                   # the format, the rate, ffmpeg: checked now
    return frames.load(args.folder, args.frames), out, size


def animate_run(args, context) -> int:
    from ..views import animation
    loaded, out, size = context
    path = animation.write(loaded, out, args.quantity, args.fps, size,
                           progress=progress_printer(args))
    print(f"{path}  ({loaded.count} frames from {loaded.source})")
    return 0


# -- plot ---------------------------------------------------------------------------

def plot_options(p):
    p.add_argument("folder", metavar="DIR", help="a run folder (granchain run's --out)")
    p.add_argument("--space-time", dest="space_time", action="store_true", required=True,
                   help="velocity over depth and time in one picture, theory's leading "
                        "front drawn over it")
    p.add_argument("--frames", default="probes", choices=("probes", "trajectory"),
                   help="the run's probes (default: dense in time, at log-spaced depths) or "
                        "its trajectory (kept with --trajectory: every grain, at its frames)")
    p.add_argument("--out", default=None,
                   help="the picture (default DIR_NAME.spacetime.png in this folder)")


def plot_prepare(args):
    from ..views import frames, spacetime
    folder = Path(args.folder).expanduser()
    out = frames.target(args.out or f"{folder.resolve().name}.spacetime.png", run=folder)
    return spacetime.from_folder(folder, source=args.frames), out


def plot_run(args, context) -> int:
    from .. import plots
    ax, out = context
    plots.publish(out, lambda tmp: plots.save(ax, tmp))
    print(out)
    return 0


# -- export -------------------------------------------------------------------------

EXPORT_FORMATS = ("extxyz", "lammps-dump", "netcdf")     # views.export.FORMATS


def export_options(p):
    _folder(p)
    p.add_argument("--format", required=True, choices=EXPORT_FORMATS,
                   help="extxyz (OVITO, ASE, MDAnalysis), lammps-dump (OVITO, VMD, MDAnalysis) "
                        "or netcdf (xarray; needs granchain[netcdf])")
    p.add_argument("--out", required=True, help="the file to write")


def export_prepare(args):
    from ..views import export, frames
    export.check_format(args.format)
    return frames.load(args.folder, args.frames), export.check_out(args.folder, args.out)


def export_run(args, context) -> int:
    from ..views import export
    loaded, out = context
    path = export.write(loaded, out, args.format, progress=progress_printer(args))
    print(f"{path}  ({loaded.count} frames of {len(loaded.grain)} grains from {loaded.source})")
    return 0
