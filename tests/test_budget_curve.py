"""The budget curve: one sweep per strategy, a table and a figure from the stored results."""

import csv

from sweep_helpers import write_tiny_experiment

from pcnav.budget_curve import curve_markdown, smallest_budget_within
from pcnav.cli import main
from pcnav.results import ResultStore


def test_budget_curve_runs_one_sweep_per_strategy_and_tabulates_them(tmp_path):
    config = write_tiny_experiment(tmp_path)
    out = tmp_path / "curve"
    argv = ["budget-curve", str(config), "--out", str(out), "--workers", "1", "--trials", "2",
            "--strategy", "path-matrix", "--strategy", "none", "--no-progress"]
    assert main(argv) == 0
    for strategy in ("path-matrix", "none"):
        with ResultStore(out / strategy / "results.sqlite") as store:
            assert store.trial_config("tiny", 1000, 1)["replay"]["strategy"] == strategy
    rows = list(csv.DictReader((out / "budget_curve.csv").open()))
    assert [(r["strategy"], r["budget"]) for r in rows] == [
        ("path-matrix", "0"), ("path-matrix", "1000"), ("none", "0"), ("none", "1000")]
    assert all(r["episodes"] == "6" for r in rows)  # 2 trials x episodes 2-4
    # 'none' at budget 1000 replays nothing: its trials differ from budget 0 only by seed,
    # while path-matrix at 1000 learned offline; both are real medians of stored ratios.
    assert all(float(r["q1"]) <= float(r["median"]) <= float(r["q3"]) for r in rows)
    assert (out / "budget_curve.png").stat().st_size > 10_000
    assert main(argv + ["--tables-only"]) == 0  # from the stored results alone


def test_reading_finds_the_smallest_budget_within_each_threshold():
    rows = [{"world": "W", "strategy": "a", "budget": b, "median": m, "q1": m, "q3": m,
             "episodes": 3, "capped": 0} for b, m in ((0, 9.0), (10, 0.6), (100, 0.4), (1000, 0.5))]
    rows.append({"world": "W", "strategy": "b", "budget": 0, "median": 3.0, "q1": 2.0,
                 "q3": 4.0, "episodes": 3, "capped": 1})
    assert smallest_budget_within(rows, "W", "a") == 100  # near-optimal: median <= 0.5
    assert smallest_budget_within(rows, "W", "a", 1.0) == 10
    assert smallest_budget_within(rows, "W", "b") is None
    text = curve_markdown(rows)
    assert "median <= 0.5 | smallest RB with median <= 1.0 |" in text
    assert "| 100 | 10 |" in text
    assert "| b | 3.00 [2.00, 4.00] (1) | - | - | - | never | never |" in text


def test_a_bad_strategy_is_one_line_exit_2(tmp_path, capsys):
    config = write_tiny_experiment(tmp_path)
    assert main(["budget-curve", str(config), "--out", str(tmp_path / "curve"),
                 "--strategy", "telepathy"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "telepathy" in err
    assert not (tmp_path / "curve").exists()
