"""pcnav compare: a paired comparison of two sweeps of the same trials."""

import pytest
from sweep_helpers import stored_tiny_run

from pcnav.cli.main import main
from pcnav.experiment.store import ResultStore
from pcnav.studies.compare import POOLED, comparison_markdown, paired_comparison


def _rows(ratios, capped=(), budget=100):
    return [{"world": "W", "budget": budget, "trial": t, "episode": 2, "start": 2,
             "extra_step_ratio": x, "capped": t in capped} for t, x in enumerate(ratios)]


def test_paired_comparison_medians_capped_counts_and_interval():
    base = _rows([0.1, 0.2, 0.3, 0.4, 9.0], capped={4})
    remedy = _rows([0.1, 0.2, 0.5, 0.4, 0.6])
    noise = _rows([50.0] * 5, budget=0)  # another budget: ignored
    (row,) = paired_comparison(base + noise, remedy, 100, resamples=500)
    assert row["trials"] == 5 and row["baseline"] == (0.3, 0.2, 0.4)
    assert row["remedy"] == (0.4, 0.2, 0.5)
    assert (row["capped_baseline"], row["capped_remedy"]) == (1, 0)
    assert row["difference"] == pytest.approx(0.1)
    low, high = row["interval"]
    # A resampled median lies within the values: remedy 0.1-0.6, baseline 0.1-9.
    assert -8.9 <= low <= 0.1 <= high <= 0.5
    assert row["ratio"] == pytest.approx(0.4 / 0.3)
    ratio_low, ratio_high = row["ratio_interval"]
    assert 0.1 / 9.0 <= ratio_low <= 0.4 / 0.3 <= ratio_high <= 0.6 / 0.1
    same = paired_comparison(base, base, 100, resamples=200)[0]
    assert same["interval"] == (0.0, 0.0)  # paired: identical sweeps differ by exactly 0
    assert same["ratio"] == 1.0 and same["ratio_interval"] == (1.0, 1.0)
    assert "+0.10 [" in comparison_markdown([row], "bound") and "(1)" in \
        comparison_markdown([row], "bound")
    assert comparison_markdown([row], "bound").splitlines()[-1].endswith(
        f"| 1.33 [{ratio_low:.2f}, {ratio_high:.2f}] |")


def test_a_ratio_over_an_optimal_baseline_is_infinite_and_of_two_optimal_ones_1():
    optimal = _rows([0.0, 0.0, 0.0])
    (worse,) = paired_comparison(optimal, _rows([0.5, 0.5, 0.5]), 100, resamples=50)
    assert worse["ratio"] == float("inf") and worse["ratio_interval"] == (float("inf"),) * 2
    assert comparison_markdown([worse], "x").splitlines()[-1].endswith("| inf [inf, inf] |")
    (tie,) = paired_comparison(optimal, _rows([0.0, 0.0, 0.5]), 100, resamples=50)
    assert tie["ratio"] == 1.0 and tie["ratio_interval"][0] == 1.0
    assert tie["ratio_interval"][1] in (1.0, float("inf"))


def test_capped_episodes_of_another_budget_or_episode_are_not_counted():
    base = _rows([0.1, 0.2, 0.3])
    remedy = _rows([0.1, 0.2, 0.3])
    # The same trials capped at budget 0 and in episode 1: neither is compared here.
    other_budget = _rows([99.0] * 3, capped={0, 1, 2}, budget=0)
    episode_one = [{**r, "episode": 1} for r in _rows([99.0] * 3, capped={0, 1, 2})]
    (row,) = paired_comparison(base + other_budget + episode_one,
                               remedy + other_budget + episode_one, 100, resamples=50)
    assert (row["capped_baseline"], row["capped_remedy"]) == (0, 0)
    assert row["baseline"] == pytest.approx((0.2, 0.15, 0.25))


def test_the_pooled_row_takes_every_pair_once():
    base = _rows([0.1, 0.2, 0.3], capped={2}) + [
        {**r, "start": 3, "episode": 3} for r in _rows([1.0, 2.0, 3.0])]
    rows = paired_comparison(base, base, 100, resamples=50, pooled=True)
    assert [(r["world"], r["start"], r["trials"]) for r in rows] == \
        [("W", 2, 3), ("W", 3, 3), (POOLED, None, 6)]
    assert rows[-1]["capped_baseline"] == 1 and rows[-1]["baseline"][0] == pytest.approx(0.65)
    assert "| all, starts 2-4 | 0.65 [0.23, 1.75] (1 of 6) |" in comparison_markdown(rows, "x")


def test_the_command_compares_two_results_folders(tmp_path, capsys):
    base = stored_tiny_run(tmp_path / "base", "--trials", "2", "--budget", "1000")
    remedy = stored_tiny_run(tmp_path / "remedy", "--trials", "2", "--budget", "1000",
                             "--set", "replay.actor_bound=0.5")
    capsys.readouterr()
    table = tmp_path / "compare.md"
    assert main(["compare", str(base), str(remedy), "--budget", "1e3", "--name", "b = 0.5",
                 "--resamples", "100", "--out", str(table)]) == 0
    printed = capsys.readouterr().out
    assert table.read_text() == printed
    with ResultStore(base / "results.sqlite") as b, ResultStore(remedy / "results.sqlite") as r:
        expected = comparison_markdown(paired_comparison(
            b.episode_rows(), r.episode_rows(), 1000, resamples=100, pooled=True), "b = 0.5")
    assert printed == expected
    lines = printed.splitlines()
    assert "b = 0.5 median" in lines[0] and lines[-1].startswith("| all, starts 2-4 |")
    assert [line.split(" | ")[0] for line in lines[2:-1]] == ["| tiny:2", "| tiny:3", "| tiny:4"]


@pytest.mark.parametrize("flags, message", [
    (["--budget", "lots"], "--budget 'lots': not a number"),
    (["--budget", "5"], "no episodes 2-4 of budget 5"),
    (["--budget", "0", "--resamples", "0"], "--resamples 0: must be in 1..1,000,000"),
    (["--budget", "0", "--resamples", "1e12"], "--resamples '1e12': not an integer"),
    (["--budget", "0", "--seed", "-1"], "--seed -1: must be >= 0"),
    (["--budget", "0", "--name", "a|b"], "--name 'a|b': a column label"),
    (["--budget", "0", "--name", "a\nb"], "--name 'a\\nb': a column label"),
])
def test_bad_input_is_one_line_exit_2(tmp_path, capsys, flags, message):
    base = stored_tiny_run(tmp_path, "--trials", "1", "--budget", "0")
    capsys.readouterr()
    assert main(["compare", str(base), str(base), *flags]) == 2
    err = capsys.readouterr().err
    assert err.startswith("pcnav: error: ") and message in err and err.count("\n") == 1


def test_two_folders_of_other_trials_are_refused(tmp_path, capsys):
    base = stored_tiny_run(tmp_path / "base", "--trials", "2", "--budget", "1000")
    other = stored_tiny_run(tmp_path / "other", "--trials", "2", "--budget", "1000",
                            "--seed", "7")
    capsys.readouterr()
    assert main(["compare", str(base), str(other), "--budget", "1e3", "--out",
                 str(tmp_path / "c.md")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "has seed" in err and "not the same trials" in err
    assert not (tmp_path / "c.md").exists()
    moved = stored_tiny_run(tmp_path / "moved", "--trials", "2", "--budget", "1000")
    with ResultStore(moved / "results.sqlite") as store:  # as if another layout ran there
        store._db.execute("UPDATE worlds SET fingerprint = 'another'")
    assert main(["compare", str(base), str(moved), "--budget", "1e3"]) == 2
    assert "world 'tiny' differs" in capsys.readouterr().err
