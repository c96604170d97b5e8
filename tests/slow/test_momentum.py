"""Momentum changes exactly by the external impulses, over generated scenes
(hypothesis)."""


import numpy as np
from hypothesis import event, example, given, note, settings
from hypothesis import strategies as st

from granchain.model.plan import plan
from granchain.model.scene import Scene

from generated import scenes
from momentum_run import momentum_run, momentum_steps, with_step


@settings(max_examples=40)
@given(pl=scenes(), fraction=st.floats(0.05, 0.9))
@example(pl=plan(Scene(grains=30, gravity=0.0, v_impulse=10.0)), fraction=0.5)
@example(pl=plan(Scene(grains=60, v_impulse=1e3)), fraction=0.8)
@example(pl=plan(Scene(grains=1, p=1.0, gravity=0.0, v_impulse=1.0)), fraction=0.3)
@example(pl=plan(Scene(grains=100, p=2.0, gravity=0.3, v_impulse=1.0)), fraction=0.9)
def test_momentum_changes_exactly_by_the_external_impulses(pl, fraction):
    pl = with_step(pl, fraction)   # any stable step: the identity holds whatever the step
    scene = pl.scene
    steps = momentum_steps(pl)
    single = momentum_run(pl, [scene.v_impulse], steps, batched=False)
    impulses = sorted({scene.v_impulse, 0.1 * scene.v_impulse, 1e-3 * scene.v_impulse}
                      | ({0.0} if scene.gravity > 0 else set()), reverse=True)
    batch = momentum_run(pl, impulses, steps, batched=True)
    for run, v in ((single, [scene.v_impulse]), (batch, impulses)):
        moving = np.array(v) > 0            # a chain at rest moves by its rounding alone
        note(f"{steps} steps, |P - predicted| / bound {np.max(run['worst']):.3g}, "
             f"bound / stake {np.max(run['bound'][..., moving] / run['stake'][..., moving], initial=0):.3g}")
        assert np.all(run["worst"] <= 1.0)
        # the bound is far below the momentum the floor and the impulse move, so a
        # lost or doubled impulse would show
        assert np.all(run["bound"][..., moving] <= 1e-10 * run["stake"][..., moving])
    event("top contact opened" if single["opened"] else "top contact stayed closed")
    event("gravity 0" if scene.gravity == 0 else "gravity > 0")
