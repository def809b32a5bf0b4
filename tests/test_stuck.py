"""pcnav stuck: a stored capped episode rerun and drawn; anything else refused."""

import pytest
from sweep_helpers import stored_tiny_run

from pcnav.analysis import comparison_markdown, load_stuck_case, oscillation, paired_comparison
from pcnav.cli import main
from pcnav.results import ResultStore


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    out = stored_tiny_run(tmp_path_factory.mktemp("stuck"), "--trials", "2", "--budget", "1000")
    with ResultStore(out / "results.sqlite") as store:
        rows = store.episode_rows()
    capped = [r for r in rows if r["capped"]]
    reached = [r for r in rows if not r["capped"]]
    assert capped and reached  # max_actions = 60 on the tiny world: some of each
    return out, capped[0], reached[0]


def _argv(out, row, png):
    return ["stuck", str(out), "--world", "tiny", "--budget", str(row["budget"]),
            "--trial", str(row["trial"]), "--episode", str(row["episode"]), "--out", str(png)]


def test_a_capped_episode_is_rerun_exactly_and_drawn(results, tmp_path, capsys):
    out, capped, _ = results
    case = load_stuck_case(out, "tiny", capped["budget"], capped["trial"], capped["episode"])
    # The rerun is checked against every stored episode up to this one; its own actions too.
    assert case.start.record["actions"] == capped["actions"] == 60
    assert case.start.record["capped"]
    points, counts = oscillation(case.start.record["true_xy"])
    assert counts.sum() == 61 and (counts[:-1] >= counts[1:]).all()
    png = tmp_path / "stuck.png"
    assert main(_argv(out, capped, png)) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20_000
    assert "60 actions" in capsys.readouterr().out


@pytest.mark.parametrize("change, message", [
    ({}, "reached the goal"),
    ({"trial": 7}, "no trial tiny RB=1e3 trial 7"),
    ({"episode": 5}, "has episodes 1-4"),
])
def test_anything_but_a_stored_capped_episode_is_one_line_exit_2(results, tmp_path, capsys,
                                                                 change, message):
    out, _, reached = results
    png = tmp_path / "stuck.png"
    assert main(_argv(out, {**reached, **change}, png)) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err and err.startswith("pcnav: error:")
    assert not png.exists()


def _rows(ratios, capped=()):
    return [{"world": "W", "budget": 100, "trial": t, "episode": 2, "start": 2,
             "extra_step_ratio": x, "capped": t in capped} for t, x in enumerate(ratios)]


def test_paired_comparison_medians_capped_counts_and_interval():
    base = _rows([0.1, 0.2, 0.3, 0.4, 9.0], capped={4})
    remedy = _rows([0.1, 0.2, 0.5, 0.4, 0.6])
    noise = [{**r, "budget": 0} for r in _rows([50.0] * 5)]  # another budget: ignored
    (row,) = paired_comparison(base + noise, remedy, 100, resamples=500)
    assert row["trials"] == 5 and row["baseline"] == (0.3, 0.2, 0.4)
    assert row["remedy"] == (0.4, 0.2, 0.5)
    assert (row["capped_baseline"], row["capped_remedy"]) == (1, 0)
    assert row["difference"] == pytest.approx(0.1)
    low, high = row["interval"]
    # A resampled median lies within the values: remedy 0.1-0.6, baseline 0.1-9.
    assert -8.9 <= low <= 0.1 <= high <= 0.5
    same = paired_comparison(base, base, 100, resamples=200)[0]
    assert same["interval"] == (0.0, 0.0)  # paired: identical sweeps differ by exactly 0
    assert "+0.10 [" in comparison_markdown([row], "bound") and "(1)" in \
        comparison_markdown([row], "bound")
