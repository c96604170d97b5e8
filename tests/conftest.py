"""Shared factories. Tiers: unit tests need no LAMMPS; ``lammps``-marked tests
run the real engine on small chains (seconds); ``slow`` ones are the full
validation runs, run with ``pytest -m slow``."""

import pytest
from hypothesis import HealthCheck, settings

from workflow.scene import Scene

# Property tests (tests/test_properties.py) draw the same examples on every run
# (derandomize), so a failure in CI reproduces locally; no example database is
# written and no per-example deadline applies (a LAMMPS run's wall time varies).
# Each test sets its own max_examples; ``pytest --hypothesis-profile explore``
# draws fresh random examples instead.
settings.register_profile("granchain", deadline=None, derandomize=True, database=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("explore", parent=settings.get_profile("granchain"),
                          derandomize=False)
settings.load_profile("granchain")


@pytest.fixture
def make_scene():
    """Scenes with small defaults that keep a test fast; override any field."""
    def make(**changes):
        base = dict(grains=200, v_impulse=1e-3)
        base.update(changes)
        return Scene(**base)
    return make
