"""The sweep's figures: what each draws, read back from the axes."""

from pathlib import Path

import numpy as np
import pytest
from test_report import _row

from pcnav.report.figures import plot_extra_step_ratios, plot_trajectories
from pcnav.report.tables import group_rows, paper_value, quartiles
from pcnav.sim.world import load_world

M000 = load_world(Path(__file__).resolve().parents[1] / "worlds/M000.toml")


def test_fig6_draws_one_box_per_episode_and_budget_and_the_papers_medians():
    rows = [_row("M000", b, t, e, float(10 * e + t + (b > 0)))
            for b in (0, 16_000_000) for t in range(3) for e in (1, 2, 3, 4)]
    rows.append(_row("M104", 0, 0, 1, 99.0))  # another world: not drawn
    fig, ax = plot_extra_step_ratios(rows, "M000")
    box = 0.8 / 2 * 0.85  # the width of each of the two budgets' boxes; caps are half that
    medians = [line for line in ax.get_lines() if line.get_color() == "black"
               and len(line.get_xdata()) == 2 and np.ptp(line.get_ydata()) == 0
               and np.ptp(line.get_xdata()) == pytest.approx(box)]
    assert len(medians) == 8  # 4 episodes x 2 budgets
    drawn = sorted(float(line.get_ydata()[0]) for line in medians)
    assert drawn == sorted(10 * e + 1 + b for b in (0, 1) for e in (1, 2, 3, 4))
    paper = [line for line in ax.get_lines() if line.get_marker() == "x" and
             len(line.get_xdata())]  # one line of marks per budget
    assert [line.get_ydata().tolist() for line in paper] == \
        [[paper_value("M000", e, b) for e in (1, 2, 3, 4)] for b in (0, 16_000_000)]
    assert [t.get_text() for t in ax.get_legend().get_texts()] == \
        ["RB = 0", "RB = 16e6", "paper's median"]
    assert "3 trials per budget" in ax.get_title()


def test_fig7_draws_each_episode_trajectory():
    class Episode:
        def __init__(self, k):
            self.episode, self.actions, self.capped = k, 2, k == 4
            self.true_xy = np.array([[0.0, 0.0], [0.08 * k, 0.0], [0.08 * k, 0.08]])

    trial = type("Trial", (), {"episodes": [Episode(k) for k in (1, 2, 3, 4)],
                               "budget": 1000, "trial": 7})()
    fig, ax = plot_trajectories(trial, M000)
    lines = [line for line in ax.get_lines() if line.get_label().startswith("ep ")]
    assert [line.get_label() for line in lines][-1] == "ep 4: 2 actions (capped)"
    for line, ep in zip(lines, trial.episodes, strict=True):
        np.testing.assert_array_equal(line.get_xydata(), ep.true_xy)
    assert ax.get_title() == "M000, RB = 1e3, trial 7"


def test_one_grouping_and_quartile_helper():
    rows = [{"k": k, "v": v} for k, v in (("b", 1.0), ("a", 4.0), ("b", 3.0), ("b", 2.0))]
    groups = group_rows(rows, lambda r: r["k"])
    assert list(groups) == ["b", "a"] and [r["v"] for r in groups["b"]] == [1.0, 3.0, 2.0]
    assert quartiles(r["v"] for r in groups["b"]) == (1.5, 2.0, 2.5)
    assert quartiles([5.0]) == (5.0, 5.0, 5.0)
