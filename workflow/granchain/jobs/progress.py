"""Progress of a job over many scenes: one status line on stderr."""

from __future__ import annotations

import sys
import time


class Progress:
    """One status line on stderr: a bar, counts and an ETA from the scenes run
    so far, weighted by cost: ``costs`` are the predicted costs of the scenes
    to compute (any unit), ``cached`` the scenes already stored. The costliest
    scenes go first, so counting scenes alone would overstate what is left."""

    def __init__(self, costs: list[float], cached: int, stream=sys.stderr, quiet=False):
        self.total, self.cached, self.done, self.failed = len(costs) + cached, cached, 0, 0
        self.cost_left, self.cost_done = float(sum(costs)), 0.0
        self.stream, self.quiet = stream, quiet
        self.t0 = time.perf_counter()
        self.tty = hasattr(stream, "isatty") and stream.isatty()

    def line(self) -> str:
        finished = self.cached + self.done + self.failed
        width = 30
        fill = int(width * finished / self.total) if self.total else width
        computed = self.done + self.failed
        todo = self.total - finished
        elapsed = time.perf_counter() - self.t0
        eta = (f"ETA {_clock(elapsed / self.cost_done * self.cost_left)}"
               if computed and todo and self.cost_done > 0 else ("done" if not todo else "ETA ..."))
        return (f"[{'#' * fill}{'.' * (width - fill)}] {finished}/{self.total} scenes "
                f"({self.cached} cached, {self.failed} failed), {_clock(elapsed)} elapsed, {eta}")

    def update(self, ok: bool, note: str = "", cost: float = 0.0):
        """One scene finished (``ok`` or failed), of predicted ``cost``."""
        self.cost_done += cost
        self.cost_left = max(self.cost_left - cost, 0.0)
        if ok:
            self.done += 1
        else:
            self.failed += 1
        if self.quiet:
            return
        if note:
            self.stream.write(("\r\033[K" if self.tty else "") + note + "\n")
        self.stream.write(("\r\033[K" + self.line()) if self.tty else self.line() + "\n")
        self.stream.flush()

    def note(self, text: str):
        if not self.quiet:
            self.stream.write(text + "\n")
            self.stream.flush()

    def start(self):
        if not self.quiet:
            self.stream.write(self.line() + ("" if self.tty else "\n"))
            self.stream.flush()

    def close(self):
        if not self.quiet and self.tty:
            self.stream.write("\n")
            self.stream.flush()


def _clock(seconds: float) -> str:
    seconds = int(round(seconds))
    return f"{seconds // 60}m{seconds % 60:02d}s" if seconds >= 60 else f"{seconds}s"
