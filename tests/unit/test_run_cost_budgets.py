"""``granchain bench --run`` sets its figures against its budgets
(jobs/bench/end_to_end.BUDGETS): a figure at its budget is within it, one above is
not, and the README's table says so for each."""

from granchain.jobs.bench import end_to_end


def summary(run, overhead, disk_bytes):
    return {"run_over_baseline_deck": {"median": run, "min": run, "max": run},
            "overhead_over_engine": {"median": overhead, "min": overhead, "max": overhead},
            "tiny_scene": {"disk_bytes": disk_bytes}}


def test_a_figure_at_its_budget_is_within_and_one_above_is_not():
    at = end_to_end.budgets(summary(1.0, 0.15, 100 * 1024))
    assert {name: b["within"] for name, b in at.items()} == dict.fromkeys(end_to_end.BUDGETS, True)
    above = end_to_end.budgets(summary(1.315, 0.151, 128 * 1024))
    assert {name: b["within"] for name, b in above.items()} == \
        dict.fromkeys(end_to_end.BUDGETS, False)
    assert above["tiny_scene_kib"] == {"at_most": 100, "measured": 128.0, "within": False}


def test_the_readme_sets_each_figure_against_its_budget():
    s = summary(1.315, 0.144, 128 * 1024)
    s.update({"command": ["granchain", "run"], "baseline_commit": "071d250", "repeats": 5,
              "crosscheck": ["passed"], "phases": {"deck": "the deck written"},
              "phases_median_s": {"deck": 0.14},
              "deck_over_baseline_deck": {"median": 1.025, "min": 0.961, "max": 1.061},
              "median_s": dict.fromkeys(("process_s", "run_s", "engine_s", "reference_s",
                                         "baseline_deck_s", "deck_s"), 1.0)})
    s["tiny_scene"].update({"command": ["granchain", "sweep", "--diameter", "8 mm"],
                            "status": "ok", "verify": "intact", "bytes": 53,
                            "files": [{"file": ".granchain", "bytes": 53, "disk_bytes": 4096}]})
    s["budgets"] = end_to_end.budgets(s)
    text = end_to_end.report(s)
    assert "| run / baseline deck (median) | 1 | 1.315 | no |" in text
    assert "| overhead_s / engine_s (median) | 0.15 | 0.144 | yes |" in text
    assert "| a sweep's small scene on disk, KiB (`du -sk`) | 100 | 128 | no |" in text
    assert "| `.granchain` | 53 | 4,096 |" in text
    assert "`granchain sweep --diameter '8 mm'`" in text      # as a shell takes it
