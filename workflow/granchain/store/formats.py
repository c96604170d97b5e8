"""The formats granchain writes: JSON (NaN as null), CSV (floats that round-trip,
NaN as an empty cell), each written whole (``fs.write_atomic``), and NumPy
archives, written in place inside a staging folder that is published whole."""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

import numpy as np

from .fs import named, write_atomic


def plain(obj):
    """JSON-ready: NaN and inf become null, numpy scalars plain numbers."""
    return _clean(obj)


def _clean(obj):
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _clean(obj.tolist())
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return float(obj) if math.isfinite(obj) else None
    return obj


def json_text(obj) -> str:
    return json.dumps(_clean(obj), indent=2, allow_nan=False) + "\n"


def json_line(obj, clean: bool = True) -> str:
    """``obj`` as ``json_text`` has it, on one line (a journal's entry);
    ``clean=False`` for an object already ``plain``."""
    return json.dumps(_clean(obj) if clean else obj, allow_nan=False,
                      separators=(",", ":")) + "\n"


def json_rows(head: dict, name: str, rows: list) -> str:
    """``head`` with the list ``rows`` under ``name``, one row to a line: a
    table thousands of rows long, written and read fast (rows already ``plain``)."""
    lines = ",\n".join(json.dumps(r, allow_nan=False, separators=(",", ":")) for r in rows)
    text = json.dumps(_clean(head), allow_nan=False, separators=(",", ":"))
    return (text[:-1] + ("," if head else "") + f'\n"{name}":[\n{lines}\n]}}\n')



def write_json(path: Path, obj) -> None:
    write_atomic(path, json_text(obj))


def _cell(v) -> str:
    if isinstance(v, (float, np.floating)):
        return repr(float(v)) if math.isfinite(v) else ""    # empty = not measured
    if isinstance(v, (int, np.integer)) and not isinstance(v, bool):
        return str(int(v))
    return str(v)


def write_csv(path: Path, rows, columns) -> None:
    """Rows (dicts) as CSV: floats round-trip, NaN is an empty cell."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for row in rows:
        w.writerow([_cell(row[c]) for c in columns])
    write_atomic(path, buf.getvalue())


def read_csv_rows(path: Path) -> list[dict[str, str]]:
    """The rows of a CSV file as ``write_csv`` wrote it, each a dict of its cells."""
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    if not rows:
        raise ValueError("empty")
    head, body = rows[0], rows[1:]
    if any(len(r) != len(head) for r in body):
        raise ValueError(f"a row does not have the header's {len(head)} cells")
    return [dict(zip(head, r)) for r in body]


def read_csv(path: Path) -> dict[str, np.ndarray]:
    """A numeric table that ``write_csv`` wrote, by column (an empty cell is NaN)."""
    rows = read_csv_rows(path)
    return {c: np.array([float(r[c]) if r[c] else np.nan for r in rows])
            for c in (rows[0] if rows else {})}


def save_npz(path: Path, arrays: dict) -> None:
    """NumPy arrays to ``path``, compressed (zip deflate: a probe's record is
    mostly the chain at rest before the front; 132 KB to 60 KB on a 30-bead
    scene), written in place: only into a staging folder (``publish.staging``), made
    durable when it is sealed and seen only once it is published whole."""
    try:
        with open(path, "wb") as fh:
            np.savez_compressed(fh, **arrays)
    except OSError as exc:
        raise named(exc, path) from exc
