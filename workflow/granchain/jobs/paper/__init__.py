"""The paper's simulation section, reproduced: its scenes, figures and tables,
and the crossover it leaves open (Phys. Rev. E 63, 061310).

``reproduce(out)`` runs every scene of Figs. 1-4 as one sweep (stored and
resumable, see ``sweep``), then writes into ``out`` the figures (PNG), the
tables (CSV and JSON) and a README that sets our exponents beside the paper's
and the theory's. Every file is written to a temporary name and renamed, so
an interrupted run leaves the previous files whole.

By part: ``scenes`` (which runs make the figures), ``tables`` (the stored
scenes' rows), ``figures``, ``statements`` (what differs and why, computed),
``report`` (the README).
"""

from __future__ import annotations

import time
from pathlib import Path

from .figures import fig1, fig1_animation, fig1_space_time, fig2, fig3, fig4, fig_crossover
from .report import readme
from .scenes import CANONICAL_DECKS, FULL, PAPER, QUICK, Figures, figures_for
from .statements import discussion
from .tables import (CROSSOVER_COLUMNS, EXPONENT_COLUMNS, crossover_rows, exponent_rows, load,
                     scaling_fits)
from .. import sweep
from ... import plots, record, store
from ...engines.lammps import deck
from ...model.plan import plan as make_plan

__all__ = ["reproduce", "CANONICAL_DECKS", "FULL", "PAPER", "QUICK", "Figures", "figures_for"]


def reproduce(out, quick: bool = False, jobs: int | None = None, decks: Path | None = None,
              quiet: bool = False, grains: int | None = None, scheduler: str | None = None,
              cluster: dict | None = None, figures: Figures | None = None) -> dict:
    """Run the plan's scenes (reusing stored ones) and write every figure and table;
    ``grains`` replaces the plan's chain length; ``scheduler``/``cluster`` as
    for ``sweep.run``; ``figures`` makes these figures instead of the plan's
    (``figures_for``): fewer impulses or values of p, say."""
    t0 = time.perf_counter()
    plan = figures if figures is not None else figures_for(quick, grains)
    out = store.check_writable(out)
    scenes = plan.scenes()
    result = sweep.run(scenes, out, jobs=jobs, quiet=quiet, scheduler=scheduler, cluster=cluster)
    stored = load(out, scenes)
    rows = exponent_rows(stored)
    cross = crossover_rows(plan, stored)
    scaling = scaling_fits(cross)

    store.write_csv(out / "exponents.csv", rows, EXPONENT_COLUMNS)
    store.write_json(out / "exponents.json", {"paper": PAPER, "scenes": rows})
    cross_table = [{k: r[k] for k in CROSSOVER_COLUMNS} for r in cross]
    store.write_csv(out / "crossover.csv", cross_table, CROSSOVER_COLUMNS)
    store.write_json(out / "crossover.json", {"scenes": cross_table, "scaling": scaling})

    plots.publish(out / "fig1_snapshots.png", lambda path: fig1(plan, stored, path))
    plots.publish(out / "fig1_spacetime.png", lambda path: fig1_space_time(plan, stored, path))
    fig1_animation(plan, stored, out / "fig1_animation.gif")
    fitted2 = plots.publish(out / "fig2_peaks.png", lambda path: fig2(plan, stored, path))
    plots.publish(out / "fig3_exponents_vs_impulse.png", lambda path: fig3(plan, stored, path))
    plots.publish(out / "fig4_exponents_vs_p.png", lambda path: fig4(plan, stored, path))
    plots.publish(out / "crossover.png", lambda path: fig_crossover(plan, cross, scaling, path))

    computed = sum(1 for e in result.entries if e["source"] == "computed")
    cached = sum(1 for e in result.entries if e["source"] == "cached")
    spent = {key: sum(st.record.timings.get(key) or 0.0 for st in stored.values())
             for key in ("total_s", "engine_s", "reference_s")}
    facts = {"scene_s": spent["total_s"], "lammps_s": spent["engine_s"],
             "reference_s": spent["reference_s"], "scenes": len(scenes), "computed": computed,
             "cached": cached, "failed": len(result.failures), "wall_s": time.perf_counter() - t0,
             "discussion": discussion(plan, stored, scaling, cross)}
    store.write_atomic(out / "README.md", readme(plan, stored, scaling, fitted2, facts))
    record.restate(out)                    # a shared results folder is declared again
    if decks is not None and plan == FULL:
        for name, v in CANONICAL_DECKS.items():
            folder = Path(decks) / name
            with store.staging(folder) as tmp:
                deck.write(make_plan(plan.base().replace(v_impulse=v)), tmp)
                store.publish(tmp, folder)
    return {"out": str(out), "failures": result.failures,
            **{k: v for k, v in facts.items()
               if k not in ("discussion", "scene_s", "lammps_s", "reference_s")}}
