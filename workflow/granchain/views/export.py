"""A run's whole-chain frames as files viewers open: extended XYZ, LAMMPS dump, netCDF.

The frames are the run's trajectory where it kept one, else its snapshots
(``views.frames``), in the run's output units (SI for a physical scene, the
paper's program units otherwise). The chain stands along z, positive downward
as everywhere in the project: grain ``i`` sits at x = y = 0,
z = rest position + displacement, and moves with velocity (0, 0, v). Every
float is written so that it reads back to the same float64 (``repr`` in
extended XYZ, ``%.17g`` in the dump; netCDF holds the doubles themselves).

``extxyz`` (OVITO, ASE, MDAnalysis), one frame per time; the first of a
40-grain program-unit chain (its comment is one line, cut here)::

    40
    Lattice="400.0 0.0 0.0 0.0 400.0 0.0 0.0 0.0 4099.134728923023" \
cell_origin="-200.0 -200.0 -100.0" \
Properties=species:S:1:pos:R:3:velo:R:3:displacement:R:1:radius:R:1:grain:I:1:Z:I:1 \
Time=0.0 pbc="F F F" time_unit="program time" length_unit="program length" \
velocity_unit="program velocity" grain_count=40 source=trajectory.npz
    G 0.0 0.0 0.0 0.0 0.0 0.01 0.0 50.0 1 0
    G 0.0 0.0 99.99685025147782 0.0 0.0 0.0 0.0 50.0 2 0
    ...

Per atom: species, position (0, 0, z), ``velo`` (0, 0, v), ``displacement``,
``radius``, ``grain``, ``Z``. ``velo`` is OVITO's and QUIP's name for the
velocity; ASE keeps it as ``atoms.arrays["velo"]`` (ASE's own velocities come
from momenta, which the file does not hold), and the comment's keys in
``atoms.info`` (``Time`` a float64, the units strings). ``radius`` lets OVITO
draw each grain at its size; ``grain`` is the grain's number (0 is a striker).
``Z`` = 0 is ASE's dummy atom X: the grains are no element, and ASE needs a
chemical symbol or an atomic number per atom (it reads ``Z`` before the
species); OVITO and MDAnalysis read the species. Species: ``G`` for a
program-unit grain, the material's name for a bead (``steel``,
``tungsten_carbide``), ``S`` for a striker. Where the frames hold no
displacements (runs written before they were kept), z is the rest position and
``displacement`` is left out. The box is the same in every frame,
``BOX_WIDTH`` diameters wide in x and y, the chain's extent (at rest and
moving) plus one diameter at each end in z, and open (``pbc="F F F"``);
``cell_origin`` (read by OVITO) centres it on the chain's axis.

``lammps-dump`` (OVITO, MDAnalysis): a LAMMPS text dump, per frame; the same
first frame::

    ITEM: TIMESTEP
    0
    ITEM: NUMBER OF ATOMS
    40
    ITEM: BOX BOUNDS ff ff ff
    -200 200
    -200 200
    -100 3999.134728923023
    ITEM: ATOMS id type x y z vx vy vz disp radius
    1 1 0 0 0 0 0 0.01 0 50
    2 1 0 0 99.996850251477824 0 0 0 0 50
    ...

TIMESTEP is the run's step, time / dt (exact: the frames are taken at whole
steps). ids count from 1 down the chain; type 1 is a grain, 2 a striker;
``disp`` is left out where the frames hold no displacements. The format has
no place for units, and none is added (MDAnalysis reads the ITEM lines in a
fixed order, so an extra ITEM line would break it): the dump is in the run's
output units, which its ``scene.json`` ``units`` names; export extxyz or
netCDF to have them in the file.

``netcdf`` (xarray, scipy, ncdump): dims (time, grain); variables
``velocity``, ``displacement`` (where the frames hold them), ``position``
(rest + displacement) over (time, grain) and ``rest_position`` over (grain),
coordinates ``time`` and ``grain``, each with its ``units`` attribute; global
attributes name the title, the source file, the scene's p and grains, the unit
system and the time step. Written by xarray through scipy as netCDF3 (64-bit
offset), which every netCDF reader opens, whatever else is installed; xarray is
optional (``pip install 'granchain[netcdf]'``).

Files are written whole (``store.new_file``): an export cut short is never
left under its name.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from .. import store
from ..version import __version__
from ..errors import InputError
from .frames import Frames, diameters as grain_diameters, load, target, timestep

FORMATS = ("extxyz", "lammps-dump", "netcdf")
SUFFIXES = {"extxyz": ".extxyz", "lammps-dump": ".dump", "netcdf": ".nc"}
BOX_WIDTH = 4             # the box's width in x and y, in (largest) grain diameters
STRIKER, GRAIN = "S", "G"
GRAIN_TYPE, STRIKER_TYPE = 1, 2
STEP_SLACK = 1e-6         # a frame's time / dt may miss a whole step by rounding alone
NETCDF_HINT = "netcdf export needs xarray: pip install 'granchain[netcdf]'"
TITLE = "granchain: the whole chain's grain velocities and displacements"


def check_format(fmt: str) -> str:
    """``fmt`` when it is one of ``FORMATS`` and can be written here; else a one-line error."""
    if fmt not in FORMATS:
        raise InputError("--format", fmt, f"expected one of {', '.join(FORMATS)}")
    if fmt == "netcdf":
        try:
            import xarray  # noqa: F401
        except ImportError:
            raise InputError("--format", fmt, NETCDF_HINT) from None
    return fmt


# -- what every format shows ------------------------------------------------------------

def diameters(frames: Frames) -> np.ndarray:
    """Each grain's diameter (N,) in the run's output units."""
    return grain_diameters(frames.plan)


def positions(frames: Frames) -> np.ndarray:
    """z of every grain in every frame (F, N): rest position plus displacement
    (the rest position alone where the frames hold no displacements)."""
    rest = np.broadcast_to(frames.position, frames.velocity.shape)
    return rest + frames.displacement if frames.displacement is not None else rest.copy()


def box(frames: Frames, z: np.ndarray | None = None) -> np.ndarray:
    """The bounds ((xlo, xhi), (ylo, yhi), (zlo, zhi)) enclosing every frame of
    the chain: ``BOX_WIDTH`` diameters in x and y, one diameter beyond its
    extent (at rest and moving) at each end in z."""
    d = float(diameters(frames).max())
    z = positions(frames) if z is None else z
    lo = min(float(frames.position.min()), float(z.min(initial=np.inf))) - d
    hi = max(float(frames.position.max()), float(z.max(initial=-np.inf))) + d
    half = 0.5 * BOX_WIDTH * d
    return np.array([[-half, half], [-half, half], [lo, hi]])


def _name(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_]+", "_", text).strip("_") or "B"


def species(frames: Frames) -> list[str]:
    """Each grain's species (N,): ``S`` for a striker (grain 0), the material's
    name for a bead, ``G`` for a program-unit grain."""
    chain = frames.plan.scene.chain
    names = [_name(m.name) for m in chain.beads()[1]] if chain is not None else None
    return [STRIKER if g == 0 else (names[g - 1] if names else GRAIN) for g in frames.grain]


def steps(frames: Frames) -> np.ndarray:
    """Each frame's step number (F,): time / dt, dt in the run's output units.
    The frames were taken at whole steps; a time off the step grid means the
    scene plans differently now than when it ran, and is refused."""
    dt = timestep(frames.plan)
    exact = np.asarray(frames.time, float) / dt
    whole = np.rint(exact)
    off = np.abs(exact - whole)
    if off.size and off.max() > STEP_SLACK * max(1.0, float(np.abs(whole).max())):
        k = int(np.argmax(off))
        raise InputError("DIR", frames.source, f"its frame at t = {frames.time[k]!r} is not a whole "
                                               f"step of dt = {dt!r}; the scene plans differently "
                                               "now than when it ran: run it again")
    return whole.astype(np.int64)


def _value(text) -> str:
    """An extxyz comment value, quoted where it holds a space."""
    text = str(text).replace('"', "'")
    return f'"{text}"' if re.search(r"[\s=,]", text) or not text else text


# -- extended XYZ -----------------------------------------------------------------------

def extxyz_frames(frames: Frames):
    """The extended XYZ text of each frame in turn (``str``, its lines ending in newlines)."""
    z = positions(frames)
    (xlo, xhi), (ylo, yhi), (zlo, zhi) = box(frames, z).tolist()
    moved = frames.displacement is not None
    props = "species:S:1:pos:R:3:velo:R:3" + (":displacement:R:1" if moved else "") + \
        ":radius:R:1:grain:I:1:Z:I:1"
    lattice = f"{xhi - xlo!r} 0.0 0.0 0.0 {yhi - ylo!r} 0.0 0.0 0.0 {zhi - zlo!r}"
    keys = (f'Lattice="{lattice}" cell_origin="{xlo!r} {ylo!r} {zlo!r}" Properties={props}')
    tail = " ".join(f"{k}={_value(v)}" for k, v in (
        ("pbc", "F F F"), ("time_unit", frames.units["time"]),
        ("length_unit", frames.units["length"]), ("velocity_unit", frames.units["velocity"]),
        ("grain_count", len(frames.grain)), ("source", frames.source)))
    head = [f"{s} 0.0 0.0" for s in species(frames)]
    tails = [f"{r!r} {g} 0" for r, g in zip((0.5 * diameters(frames)).tolist(),
                                            frames.grain.tolist())]
    n = len(frames.grain)
    for k in range(frames.count):
        zs, vs = z[k].tolist(), frames.velocity[k].tolist()
        us = frames.displacement[k].tolist() if moved else None
        lines = [f"{n}\n", f"{keys} Time={float(frames.time[k])!r} {tail}\n"]
        if moved:
            lines += [f"{h} {a!r} 0.0 0.0 {v!r} {u!r} {t}\n"
                      for h, a, v, u, t in zip(head, zs, vs, us, tails)]
        else:
            lines += [f"{h} {a!r} 0.0 0.0 {v!r} {t}\n" for h, a, v, t in zip(head, zs, vs, tails)]
        yield "".join(lines)


# -- LAMMPS dump ------------------------------------------------------------------------

def dump_frames(frames: Frames):
    """The LAMMPS dump text of each frame in turn."""
    z = positions(frames)
    bounds = box(frames, z)
    step = steps(frames)
    moved = frames.displacement is not None
    n = len(frames.grain)
    header = ("ITEM: NUMBER OF ATOMS\n%d\nITEM: BOX BOUNDS ff ff ff\n" % n
              + "".join("%.17g %.17g\n" % tuple(b) for b in bounds.tolist())
              + "ITEM: ATOMS id type x y z vx vy vz" + (" disp" if moved else "") + " radius\n")
    ids = range(1, n + 1)
    types = [STRIKER_TYPE if g == 0 else GRAIN_TYPE for g in frames.grain.tolist()]
    radius = ["%.17g" % r for r in (0.5 * diameters(frames)).tolist()]
    for k in range(frames.count):
        zs, vs = z[k].tolist(), frames.velocity[k].tolist()
        lines = [f"ITEM: TIMESTEP\n{int(step[k])}\n", header]
        if moved:
            us = frames.displacement[k].tolist()
            lines += ["%d %d 0 0 %.17g 0 0 %.17g %.17g %s\n" % row
                      for row in zip(ids, types, zs, vs, us, radius)]
        else:
            lines += ["%d %d 0 0 %.17g 0 0 %.17g %s\n" % row
                      for row in zip(ids, types, zs, vs, radius)]
        yield "".join(lines)


def _some(frames: Frames) -> Frames:
    if frames.count == 0:
        raise InputError("DIR", frames.source, "holds no frames to export")
    return frames


def _write_text(frames: Frames, out, fmt: str, texts, progress) -> Path:
    out = target(out)
    every = -(-frames.count // 10)          # about ten reports
    with store.new_file(out, suffix=".tmp" + SUFFIXES[fmt]) as tmp:
        with open(tmp, "w", encoding="ascii", newline="\n") as fh:
            for k, text in enumerate(texts):
                fh.write(text)
                if (k + 1) % every == 0 or k + 1 == frames.count:
                    progress(f"{fmt}: frame {k + 1} of {frames.count}")
    return out


def write_extxyz(frames: Frames, out, progress=lambda msg: None) -> Path:
    """``frames`` as an extended XYZ trajectory in ``out``, written whole; returns its path."""
    return _write_text(_some(frames), out, "extxyz", extxyz_frames(frames), progress)


def write_lammps_dump(frames: Frames, out, progress=lambda msg: None) -> Path:
    """``frames`` as a LAMMPS text dump in ``out``, written whole; returns its path."""
    steps(_some(frames))          # refused before the file is begun
    return _write_text(frames, out, "lammps-dump", dump_frames(frames), progress)


# -- netCDF -----------------------------------------------------------------------------

def dataset(frames: Frames):
    """The frames as an ``xarray.Dataset`` over (time, grain), float64, units as attributes."""
    check_format("netcdf")
    import xarray as xr
    u, pl = frames.units, frames.plan
    length = {"units": u["length"]}
    data = {
        "velocity": (("time", "grain"), frames.velocity,
                     {"units": u["velocity"], "long_name": "grain velocity, positive downward"}),
        "position": (("time", "grain"), positions(frames),
                     {**length, "long_name": "grain centre's depth below grain "
                                             f"{int(frames.grain[0])}'s rest position"}),
        "rest_position": (("grain",), np.asarray(frames.position, float),
                          {**length, "long_name": "grain centre's depth at t = 0"}),
    }
    if frames.displacement is not None:
        data["displacement"] = (("time", "grain"), frames.displacement,
                                {**length, "long_name": "grain displacement from rest, "
                                                        "positive downward"})
    coords = {"time": ("time", np.asarray(frames.time, float),
                       {"units": u["time"], "long_name": "time since the impulse"}),
              "grain": ("grain", frames.grain.astype(np.int32),
                        {"units": "1", "long_name": "grain number from the top (0 is a striker)"})}
    st = pl.statics
    attrs = {"title": TITLE, "source": frames.source, "p": float(pl.scene.p),
             "grains": int(st.grains), "first_grain": int(st.first_grain),
             "unit_system": st.units.system,
             "dt": timestep(pl),
             "dt_units": u["time"], "granchain_version": __version__}
    return xr.Dataset(data, coords=coords, attrs=attrs)


def write_netcdf(frames: Frames, out, progress=lambda msg: None) -> Path:
    """``frames`` as a netCDF3 file in ``out`` (xarray through scipy), written whole."""
    ds = dataset(_some(frames))
    out = target(out)
    progress(f"netcdf: {frames.count} frames of {len(frames.grain)} grains")
    encoding = {name: {"_FillValue": None} for name in (*ds.data_vars, *ds.coords)}
    encoding["grain"]["dtype"] = "int32"      # netCDF3 has no 64-bit integers
    with store.new_file(out, suffix=".tmp" + SUFFIXES["netcdf"]) as tmp:
        ds.to_netcdf(tmp, engine="scipy", format="NETCDF3_64BIT", encoding=encoding)
    progress(f"netcdf: written {out.name}")
    return out


WRITERS = {"extxyz": write_extxyz, "lammps-dump": write_lammps_dump, "netcdf": write_netcdf}


def write(frames: Frames, out, fmt: str, progress=lambda msg: None) -> Path:
    """``frames`` into ``out`` in the format ``fmt`` (one of ``FORMATS``); returns its path.
    The out name's suffix need not match: the format is explicit."""
    return WRITERS[check_format(fmt)](frames, out, progress)


def check_out(folder, out) -> Path:
    """``out`` as a file to write (``frames.target``), refused inside the run
    folder ``folder`` (an export never adds to or replaces a run's files)."""
    return target(out, run=folder)


def export(folder, out, fmt: str, source: str = "auto", progress=lambda msg: None) -> Path:
    """The frames of the run in ``folder`` (its trajectory where it kept one,
    else its snapshots; ``source`` picks) into ``out`` as ``fmt``; returns its path.

    >>> export("runs/a", "a.extxyz", "extxyz")          # doctest: +SKIP
    PosixPath('/.../a.extxyz')
    """
    check_format(fmt)
    frames = load(folder, source)
    return write(frames, check_out(folder, out), fmt, progress)
