"""The sweep's figures: what each draws, read back from the axes."""

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from matplotlib.collections import LineCollection
from test_report import _row

from pcnav.report.figures import plot_extra_step_ratios, plot_trajectories
from pcnav.report.tables import group_rows, paper_value, quartiles
from pcnav.report.trajectories import plot_episode_grid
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


def _episode(k, odometry_offset=0.0):
    true_xy = np.array([[0.0, 0.0], [0.08 * k, 0.0], [0.08 * k, 0.08]])
    return SimpleNamespace(episode=k, start=k, actions=2, optimal_actions=1, capped=k == 4,
                           true_xy=true_xy, odometry_xy=true_xy + odometry_offset)


def test_fig7_draws_one_panel_per_episode_and_budget_coloured_by_time():
    trials = [SimpleNamespace(episodes=[_episode(k) for k in (1, 2, 3, 4)], budget=b, trial=7)
              for b in (0, 1000)]
    optimal = [np.array([[0.0, 0.0], [0.1 * k, 0.1]]) for k in (1, 2, 3, 4)]
    fig = plot_trajectories(trials, M000, optimal)
    panels = [ax for ax in fig.axes if ax.get_title().startswith("episode")]
    assert len(panels) == 8  # 2 budgets x 4 episodes
    for ax, ep in zip(panels, trials[0].episodes + trials[1].episodes, strict=True):
        (path,) = [c for c in ax.collections if isinstance(c, LineCollection)]
        segments = np.array(path.get_segments())
        np.testing.assert_allclose(segments[:, 0], ep.true_xy[:-1])
        np.testing.assert_allclose(segments[:, 1], ep.true_xy[1:])
        np.testing.assert_allclose(path.get_array(), [0.0, 1.0])  # time, start to end
        dashed = [line for line in ax.get_lines() if line.get_linestyle() == "--"]
        np.testing.assert_array_equal(dashed[0].get_xydata(), optimal[ep.start - 1])
        assert f"{ep.actions} actions ({'capped' if ep.capped else 'goal'})" in ax.get_title()
    assert panels[4].get_ylabel().startswith("RB = 1e3, trial 7")
    colour_bars = [ax for ax in fig.axes if ax.get_ylabel().startswith("time")]
    assert len(colour_bars) == 1  # one shared colour bar
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "believed position (odometry, as localized)" not in legend  # kinematic: nothing to show


def test_a_trajectory_panel_shows_the_odometry_when_it_differs():
    fig = plot_episode_grid(M000, [[_episode(2, odometry_offset=0.05)]], [np.zeros((2, 2))] * 4)
    (ax,) = [ax for ax in fig.axes if ax.get_title().startswith("episode")]
    dotted = [line for line in ax.get_lines() if line.get_linestyle() == ":"]
    np.testing.assert_allclose(dotted[0].get_xydata(), _episode(2).true_xy + 0.05)
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "believed position (odometry, as localized)" in legend


def test_fig6_labels_the_linear_part_of_its_axis():
    rows = [_row("M000", 0, t, e, 0.1 * t + e) for t in range(5) for e in (1, 2, 3, 4)]
    fig, ax = plot_extra_step_ratios(rows, "M000")
    fig.canvas.draw()
    labels = [t.get_text() for t in ax.get_yticklabels()]
    assert labels[:5] == ["0", "0.5", "1", "1.5", "2"]


def test_one_grouping_and_quartile_helper():
    rows = [{"k": k, "v": v} for k, v in (("b", 1.0), ("a", 4.0), ("b", 3.0), ("b", 2.0))]
    groups = group_rows(rows, lambda r: r["k"])
    assert list(groups) == ["b", "a"] and [r["v"] for r in groups["b"]] == [1.0, 3.0, 2.0]
    assert quartiles(r["v"] for r in groups["b"]) == (1.5, 2.0, 2.5)
    assert quartiles([5.0]) == (5.0, 5.0, 5.0)


def test_capped_episodes_are_marked_on_fig6():
    from pcnav.report.figures import plot_extra_step_ratios

    rows = [{"world": "M204", "budget": b, "trial": t, "episode": e,
             "extra_step_ratio": 0.5 + t, "capped": (b, t, e) == (0, 2, 3)}
            for b in (0, 16_000_000) for t in range(3) for e in (1, 2, 3, 4)]
    fig, ax = plot_extra_step_ratios(rows, "M204")
    triangles = [line for line in ax.get_lines() if line.get_marker() == "^" and
                 len(line.get_xdata())]
    assert len(triangles) == 1 and triangles[0].get_ydata().tolist() == [2.5]
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "capped (a lower bound)" in labels
    uncapped = [dict(r, capped=False) for r in rows]
    _, ax = plot_extra_step_ratios(uncapped, "M204")
    assert "capped (a lower bound)" not in [t.get_text() for t in ax.get_legend().get_texts()]


def test_a_legend_below_one_narrow_panel_wraps_instead_of_clipping():
    from matplotlib.lines import Line2D

    from pcnav.report.plots import legend_below, new_axes

    fig, _ = new_axes(size=(3.0, 3.0))
    labels = [f"replay strategy number {k} at 16e6 events" for k in range(6)]
    legend = legend_below(fig, [Line2D([], []) for _ in labels], labels)
    narrow = legend.get_window_extent()
    assert 0 <= narrow.x0 and narrow.x1 <= fig.bbox.width
    wide, _ = new_axes(size=(16.0, 3.0))
    rows = legend_below(wide, [Line2D([], []) for _ in labels], labels).get_window_extent()
    assert rows.height < narrow.height / 2  # 6 labels in 2 rows of 4 columns, not 6 rows
