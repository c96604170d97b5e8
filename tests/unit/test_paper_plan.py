"""The reproduce plan covers the paper's figures."""

import pytest

from granchain.jobs import paper, sweep


def test_plan_covers_the_figures():
    figures = paper.FULL
    assert len(figures.impulses) == 13 and figures.impulses[0] == pytest.approx(1e-3)
    assert min(figures.fig4_p) <= 1.1 and max(figures.fig4_p) >= 3.0 and len(figures.fig4_p) >= 8
    keys = {sweep.key(s) for s in figures.scenes()}
    # 3 x 13 for Fig. 3, 3 x 5 new crossover impulses (the others are Fig. 3's), and the
    # 7 values of p in Fig. 4 that Fig. 3 lacks; Figs. 1-2 reuse Fig. 3's scenes
    assert len(keys) == 39 + 15 + 7 == 61
    assert {sweep.key(s) for s in figures.fig1()} <= keys and sweep.key(figures.weak()) in keys
