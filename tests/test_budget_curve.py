"""The budget curve: one sweep per strategy, a table and a figure from the stored results."""

import csv
import statistics

import pytest
from PIL import Image
from sweep_helpers import write_tiny_experiment

from pcnav.cli.main import main
from pcnav.experiment.store import ResultStore
from pcnav.studies.budget_curve import curve_markdown, plot_budget_curve, smallest_budget_within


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
    for r in rows:  # the stored ratios of episodes 2-4, quartiles by another implementation
        with ResultStore(out / r["strategy"] / "results.sqlite") as store:
            ratios = [e["extra_step_ratio"] for e in store.episode_rows()
                      if e["episode"] >= 2 and e["budget"] == int(r["budget"])]
        q1, median, q3 = statistics.quantiles(ratios, n=4, method="inclusive")
        assert (float(r["q1"]), float(r["median"]), float(r["q3"])) == \
            pytest.approx((q1, median, q3), abs=1e-12)
    with ResultStore(out / "none" / "results.sqlite") as store:  # 'none' replays nothing
        assert store.load_trial("tiny", 1000, 0).replays[0]["events"] == 0
    with Image.open(out / "budget_curve.png") as image:
        assert image.format == "PNG"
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


def test_the_figure_draws_each_strategy_median_against_the_budget():
    rows = [{"world": "W", "strategy": s, "budget": b, "median": m, "q1": m / 2, "q3": 2 * m,
             "episodes": 3, "capped": 0}
            for s, medians in (("a", (4.0, 1.0, 0.3)), ("b", (4.0, 3.0, 2.0)))
            for b, m in zip((0, 1000, 16_000_000), medians, strict=True)]
    rows.append({**rows[0], "world": "other", "median": 99.0})  # another world's panel
    fig, ax = plot_budget_curve(rows, "W")
    lines = {line.get_label(): line for line in ax.get_lines()}
    for strategy, medians in (("a", [4.0, 1.0, 0.3]), ("b", [4.0, 3.0, 2.0])):
        # budget 0 is drawn a decade left of the smallest positive budget (log axis)
        assert lines[strategy].get_xdata().tolist() == [100.0, 1000.0, 16e6]
        assert lines[strategy].get_ydata().tolist() == medians
    assert len(ax.collections) == 2  # one interquartile band per strategy
    assert [t.get_text() for t in ax.get_xticklabels()] == ["0", "1e3", "16e6"]
    assert ax.get_xscale() == "log" and ax.get_title() == "W"
    # the log ratio axis is labelled where the medians lie, not only at decades
    low, high = ax.get_ylim()
    labels = [t.get_text() for t in ax.get_yticklabels() if low <= t.get_position()[1] <= high]
    assert {"0.2", "0.5", "1", "2", "5"} <= set(labels)
