"""The compiled kernels against the NumPy specification on short runs, and the
window. Why the two agree bit for bit on the laws with a fast path and to
rounding otherwise, and every scheme and law over whole runs:
tests/slow/test_kernel_spec.py.
"""

import numpy as np
import pytest

from granchain import Scene, plan
from granchain.engines import reference
from granchain.model import window
from granchain.engines.reference import kernels

pytestmark = pytest.mark.skipif(not kernels.available, reason="numba is not installed")

SCENES = {"3/2": Scene(grains=200, v_impulse=0.01), "1.2": Scene(grains=150, p=1.2, v_impulse=0.01)}


def _third(scene):
    """The scene's plan over the first third of its run: the kernels do the same
    arithmetic at every step, so a third of the steps (the window's growth
    included) shows what the whole run would, at a third of the NumPy code's time."""
    return plan(scene.replace(duration=plan(scene).schedule.run_time / 3))


def _same(a, b):
    return (np.array_equal(a.trajectory.velocity, b.trajectory.velocity)
            and np.array_equal(a.trajectory.displacement, b.trajectory.displacement)
            and np.array_equal(a.trajectory.snapshot_velocity, b.trajectory.snapshot_velocity)
            and np.array_equal(a.final_psi, b.final_psi)
            and np.array_equal(a.final_velocity, b.final_velocity))


@pytest.mark.parametrize("law", ["3/2", "1.2"])
def test_compiled_is_the_numpy_code_on_a_short_run(law):
    """Verlet over a third of the run, whole chain and windowed: bit for bit
    where the law has an exact fast path, to rounding for a general p (every
    scheme and law over whole runs: tests/slow/test_kernel_spec.py)."""
    pl = _third(SCENES[law])
    for win in (False, True):
        spec = reference.run(pl, window=win, kernel="numpy")
        fast = reference.run(pl, window=win, kernel="compiled")
        if law == "3/2":
            assert _same(spec, fast), win
        else:
            scale = np.abs(spec.trajectory.velocity).max()
            assert np.abs(spec.trajectory.velocity - fast.trajectory.velocity).max() <= 1e-10 * scale
        assert spec.atom_steps == fast.atom_steps


def test_compiled_batch_rows_are_the_single_runs():
    base = Scene(grains=150)
    dt = plan(base).dt
    plans = [plan(base.replace(v_impulse=v, timestep=dt)) for v in (1e-3, 1e-2)]
    for one, row in zip((reference.run(x, kernel="compiled") for x in plans),
                        reference.run_batch(plans, kernel="compiled")):
        assert _same(one, row)


def _from_rest(pl, kernel):
    """A run from the exact equilibrium (psi = 0), grain 1 at its impulse."""
    state = reference.start([pl], "verlet", pl.dt, kernel)
    state.psi[:] = 0.0
    state.accel(state.psi, state.a)
    return state


@pytest.mark.parametrize("kernel", reference.KERNELS)
def test_window_is_bit_identical_from_the_exact_equilibrium(kernel):
    """Ahead of the front nothing moves to the last bit, so freezing it changes
    nothing: the windowed run equals the full one exactly, with the reference's
    fine blocks and with the deck's (LAMMPS's) coarse ones (the NumPy code over
    the run's first third)."""
    scene = Scene(grains=600)
    pl = plan(scene) if kernel == "compiled" else _third(scene)
    steps = pl.steps
    full = _from_rest(pl, kernel)
    reference.integrate(full, steps, lambda *a: None, [steps])
    for blocks in (window.blocks(pl, window.REFERENCE_EVERY), window.engine_blocks(pl)):
        win = _from_rest(pl, kernel)
        done = reference.integrate(win, steps, lambda *a: None, [steps], blocks)
        assert np.array_equal(full.psi, win.psi) and np.array_equal(full.v, win.v)
        assert done == window.atom_steps(blocks) < 0.75 * pl.grains * steps


def test_window_from_the_decks_start_differs_by_its_rounding_only():
    """The deck's start is the equilibrium rounded to the data file's doubles:
    the full run rings with that rounding everywhere from the first step (an
    imbalance of up to 1e5 ulps of a contact force), which the window leaves
    out ahead of the front. The difference stays at that ring's size, far below
    LAMMPS's noise floor (1e-10)."""
    pl = plan(Scene(grains=600))
    full = reference.run(pl)
    win = reference.run(pl, window=window.engine_blocks(pl))
    assert 0.0 < np.abs(full.trajectory.velocity - win.trajectory.velocity).max() < 1e-11


def test_blocks_cover_the_run_and_never_shrink():
    pl = plan(Scene())
    for blocks in (window.blocks(pl), window.blocks(pl, window.REFERENCE_EVERY)):
        ends = [e for e, _ in blocks]
        sizes = [n for _, n in blocks]
        assert ends == sorted(set(ends)) and ends[-1] == pl.steps
        assert sizes == sorted(sizes) and sizes[-1] <= pl.grains
        assert all(n % window.ROUND == 0 or n == pl.grains for n in sizes)
    deck_ends = {e for e, _ in window.blocks(pl)}
    assert set(pl.schedule.segment_ends) <= deck_ends       # a dump segment never straddles a block
    assert window.blocks(plan(Scene(window=False))) == [(pl.steps, pl.grains)]
    assert window.blocks(plan(Scene(gravity=0.0, precompression=10.0, grains=300))) \
        == [(plan(Scene(gravity=0.0, precompression=10.0, grains=300)).steps, 300)]


def test_first_call_is_timed():
    kernels.warm_up()
    assert kernels.first_call_s is not None and kernels.first_call_s >= 0.0


def test_guard_on_the_window_sees_the_whole_chains_energy():
    """Grains from n on never moved in a windowed run, so the guard sums their
    energy once, from the start: the total it then sees is the whole chain's,
    to the rounding of a sum over the chain (1e-12 of the impulse's energy)."""
    from granchain.engines.guard import Guard
    pl = plan(Scene(grains=600))
    blocks = window.engine_blocks(pl)
    state = reference.start([pl], "verlet", pl.dt)
    guard = Guard(pl, state.psi[0], state.v[0])
    mid = blocks[len(blocks) // 2][0]
    reference.integrate(state, mid, lambda *a: None, [mid], blocks)
    n = next(size for end, size in blocks if end >= mid)
    assert n < pl.grains
    assert guard.check(state.psi[0], state.v[0]) is None
    whole = guard.last
    assert guard.check(state.psi[0], state.v[0], n) is None
    assert whole != 0.0 and abs(guard.last - whole) <= 1e-12
