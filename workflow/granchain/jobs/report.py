"""What generated READMEs share: markdown tables and numbers written as the
tables write them. A report is data, then text: each job computes its rows and
statements, and its ``report`` module fills small templates from them."""

from __future__ import annotations

import math
from string import Template

import numpy as np


def table(header, rows) -> list[str]:
    """A markdown table: the header, its rule, one line per row (cells as text)."""
    return ["| " + " | ".join(header) + " |", "|" + "---|" * len(header),
            *("| " + " | ".join(str(c) for c in row) + " |" for row in rows)]


def fill(template: str, **values) -> list[str]:
    """``template`` (``string.Template``: ``$name``) filled, as lines."""
    return Template(template).substitute(values).split("\n")


def num(x, digits: int = 4, sign: bool = True) -> str:
    """A number to ``digits`` decimals (signed), ``n/a`` where there is none."""
    if x is None or not np.isfinite(x):
        return "n/a"
    return f"{x:+.{digits}f}" if sign else f"{x:.{digits}f}"


def duration(seconds: float) -> str:
    return f"{seconds:.0f} s" if seconds < 120 else f"{seconds / 60:.1f} min"


def finite(x) -> bool:
    return x is not None and math.isfinite(x)
