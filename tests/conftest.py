"""Shared factories. Tiers: unit tests need no LAMMPS; ``lammps``-marked tests
run the real engine on small chains (seconds); ``slow`` ones are the full
validation runs, run with ``pytest -m slow``."""

import pytest

from workflow.scene import Scene


@pytest.fixture
def make_scene():
    """Scenes with small defaults that keep a test fast; override any field."""
    def make(**changes):
        base = dict(grains=200, v_impulse=1e-3)
        base.update(changes)
        return Scene(**base)
    return make
