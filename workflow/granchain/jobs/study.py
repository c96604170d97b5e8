"""A sweep's study as a library value: a scene and its axes, which the command line
and ``granchain.sweep`` both build, and which gives the sweep's scenes.

``Study(fields, scene, set, materials)``: ``fields`` are a scene's inputs by field
name as a user gives them (numbers in program units, or text with units), each
of the number fields (``AXES``) one value or an axis (``a,b,c``, ``lo:hi:n``,
``lo:hi:n:lin``: ``jobs.axes``), every other field (``material``, ``floor``,
``engine``, ``pair``, ``window``, ``drive``, ...) one value; ``scene`` a scene
file, whose fields ``set`` (``PATH=VALUES``) reaches; ``materials`` a
materials file. ``scenes()`` is every combination, each built as ``granchain
run`` builds one scene and checked and planned before any runs (InputError
naming the field or option at fault).
"""

from __future__ import annotations

import dataclasses
import itertools
import math

from . import axes as ax, run as one_run
from ..errors import InputError
from ..inputs import describe
from ..model.scene import INTEGER_FIELDS

# the scene fields that take numbers, and so may be axes
AXES = ("p", "v_impulse", "grains", "gravity", "eta", "mass", "diameter", "timestep", "duration",
        "depth", "probes", "snapshots", "table_points", "tolerance", "samples_per_period",
        "crosscheck_tolerance", "precompression", "dissipation_time", "restitution")
TOLD_PLANNING = 500    # scenes whose building, checks and plans (about 3 ms each) take a second or more


@dataclasses.dataclass(frozen=True)
class Study:
    """A sweep's scene and axes (see the module)."""

    fields: tuple = ()            # ((field, value), ...), as given
    scene: str | None = None
    set: tuple = ()
    materials: str | None = None

    @classmethod
    def of(cls, scene=None, set=(), materials=None, **fields) -> "Study":
        """The study of ``fields`` by name (a list or tuple is an axis's values)."""
        given = {}
        for name, value in fields.items():
            if value is None:
                continue
            if isinstance(value, (list, tuple)):
                value = ",".join(str(v) for v in value)
            given[name] = value
        return cls(tuple(given.items()), None if scene is None else str(scene),
                   tuple(str(s) for s in set), None if materials is None else str(materials))

    def axes(self) -> dict[str, list]:
        """Each number field's values (``jobs.axes.parse_axis``), in the fields' order."""
        return {name: ax.parse_axis(name, value, name in INTEGER_FIELDS)
                for name, value in self.fields if name in AXES}

    def scenes(self, progress=None) -> list[one_run.Prepared]:
        """Every combination of the axes (and of ``set``'s values), each scene built,
        checked and planned (``run.prepare``); ``progress(message)`` is told first
        when there are enough of them for that to take a second or more."""
        axes = self.axes()
        fixed = {name: value for name, value in self.fields if name not in AXES}
        sets = [ax.parse_set(text) for text in self.set]
        if sets and self.scene is None:
            raise InputError("--set", ax.path_text(sets[0][0]),
                             "reaches the fields of a scene file; give it with --scene")
        choices = [*axes.values(), *(values for _, values in sets)]
        count = math.prod(len(values) for values in choices)
        if progress is not None and count >= TOLD_PLANNING:
            progress(f"checking and planning {count} scenes")
        out = []
        for combo in itertools.product(*choices):
            point, edits = dict(zip(axes, combo)), combo[len(axes):]

            def edit(doc, label, edits=edits):
                for (steps, _), value in zip(sets, edits):
                    doc = ax.apply(doc, steps, value, label)
                return doc
            scene = describe({**fixed, **point}, self.scene, self.materials,
                             edit if sets else None)
            out.append(one_run.prepare(scene))
        return out
