"""Shared factories and the test tiers.

Tiers are registered markers (pyproject.toml): ``unit`` needs no LAMMPS (every
test under ``tests/unit`` carries it), ``lammps`` runs the real engine on small
chains, ``slow`` marks full-size validations and whole-job smoke runs.
``pytest -m "not slow"`` is the quick loop; plain ``pytest`` runs everything.
"""

from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

from granchain import Scene, plan

# Property tests (tests/engine/test_properties.py) draw the same examples on every run
# (derandomize), so a failure in CI reproduces locally; no example database is
# written and no per-example deadline applies (a LAMMPS run's wall time varies).
# Each test sets its own max_examples; ``pytest --hypothesis-profile explore``
# draws fresh random examples instead.
settings.register_profile("granchain", deadline=None, derandomize=True, database=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("explore", parent=settings.get_profile("granchain"),
                          derandomize=False)
settings.load_profile("granchain")

UNIT = Path(__file__).parent / "unit"


def pytest_collection_modifyitems(items):
    for item in items:
        if UNIT in Path(item.fspath).parents:
            item.add_marker(pytest.mark.unit)


@pytest.fixture
def make_scene():
    """Scenes with small defaults that keep a test fast; override any field."""
    def make(**changes):
        base = dict(grains=200, v_impulse=1e-3)
        base.update(changes)
        return Scene(**base)
    return make


@pytest.fixture
def make_plan(make_scene):
    """Plans of ``make_scene``'s scenes."""
    def make(**changes):
        return plan(make_scene(**changes))
    return make
