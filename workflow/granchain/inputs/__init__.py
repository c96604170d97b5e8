"""From what a user types to a Scene: options and scene files, units (pint) and
materials files. ``fields.scene`` takes options by field name, ``files.load_file``
a TOML scene file; both check every field and name the culprit."""

from .fields import DIMENSIONAL, number, scene
from .files import load_file

__all__ = ["DIMENSIONAL", "number", "scene", "load_file"]
