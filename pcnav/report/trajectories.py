"""Trajectory figures: episodes as small multiples, one panel per episode (m).

Each panel: the world (walls, goal, numbered starts), the episode's optimal path
(dashed), the true path coloured by time (0 at the start, 1 at the last action; one
colour bar for the whole figure), its start (a ring) and end (a cross) and, for a robot
whose odometry differs from its true pose (dynamic motion), the odometry path (dotted).
Used by Fig. 7 and by ``pcnav plot trajectory``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib import colormaps
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.cm import ScalarMappable
from matplotlib.collections import LineCollection
from matplotlib.colors import ListedColormap, Normalize
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from pcnav.report.plots import plot_world
from pcnav.report.sources import Episode
from pcnav.report.tables import format_budget

TIME_CMAP = ListedColormap(colormaps["viridis"](np.linspace(0.0, 0.85, 256)), "time")
"""viridis without its last yellows, which vanish on the gold goal region."""
PANEL_SIZE = (3.3, 4.3)
"""Inches per panel (the arena is 2.2 x 3.0 m)."""
LEGEND_COLUMN = 1.9
"""Inches of figure width per column of a trajectory figure's legend."""


def plot_episode(world, episode: Episode, optimal: np.ndarray | None = None, *, ax: Any,
                 title: str | None = None) -> Any:
    """Draw one episode (true_xy, odometry_xy (actions + 1, 2) m)
    on ``ax``; ``optimal``: the (M + 1, 2) optimal path from its start. Returns ax."""
    plot_world(world, fig=ax.figure, ax=ax)
    if optimal is not None:
        ax.plot(optimal[:, 0], optimal[:, 1], "--", color="black", linewidth=1.0, zorder=4)
    xy = np.asarray(episode.true_xy, dtype=float)
    if len(xy) > 1:
        segments = np.stack([xy[:-1], xy[1:]], axis=1)
        time = np.arange(len(segments)) / max(len(segments) - 1, 1)
        lines = LineCollection(segments, cmap=TIME_CMAP, norm=Normalize(0.0, 1.0),
                               linewidths=1.3, zorder=5)
        lines.set_array(time)
        ax.add_collection(lines)
    odometry = np.asarray(episode.odometry_xy, dtype=float)
    if has_odometry_error(episode):
        ax.plot(odometry[:, 0], odometry[:, 1], ":", color="tab:red", linewidth=1.0, zorder=5)
    ax.plot(*xy[0], "o", markersize=11, markerfacecolor="none", markeredgecolor="black",
            markeredgewidth=1.5, zorder=7)
    ax.plot(*xy[-1], "X", markersize=8, color="black", markeredgecolor="white", zorder=8)
    end = "capped" if episode.capped else "goal"
    ax.set_title(title or f"episode {episode.episode}, start {episode.start}:\n"
                 f"{episode.actions} actions ({end}), optimal {episode.optimal_actions}",
                 fontsize=9)
    return ax


def has_odometry_error(episode: Episode) -> bool:
    """Whether the episode's odometry path differs from its true path (dynamic motion)."""
    return not np.allclose(episode.true_xy, episode.odometry_xy, atol=1e-9)


def plot_episode_grid(world, rows: Sequence[Sequence[Episode]], optimal: Sequence[np.ndarray],
                      *, row_labels: Sequence[str] | None = None,
                      title: str | None = None) -> Figure:
    """Small multiples: ``rows`` of episodes, one panel each;
    ``optimal[k]``: the optimal path from start k + 1. One shared time colour bar and one
    legend for the whole figure."""
    n_rows, n_cols = len(rows), max(len(r) for r in rows)
    fig = Figure(figsize=(PANEL_SIZE[0] * n_cols + 1.0, PANEL_SIZE[1] * n_rows + 0.8),
                 layout="constrained")
    FigureCanvasAgg(fig)
    axes = np.atleast_2d(fig.subplots(n_rows, n_cols, squeeze=False))
    odometry = False
    for r, episodes in enumerate(rows):
        for c in range(n_cols):
            ax = axes[r, c]
            if c >= len(episodes):
                ax.set_axis_off()
                continue
            ep = episodes[c]
            plot_episode(world, ep, optimal[ep.start - 1], ax=ax)
            odometry = odometry or has_odometry_error(ep)
            if c > 0:
                ax.set_ylabel("")
            if row_labels is not None and c == 0:
                ax.set_ylabel(f"{row_labels[r]}\ny (m)")
    fig.colorbar(ScalarMappable(Normalize(0.0, 1.0), TIME_CMAP), ax=axes.ravel().tolist(),
                 label="time: fraction of the episode's actions", shrink=0.6)
    handles = [Line2D([], [], color="tab:green", linewidth=1.3, label="true path"),
               Line2D([], [], color="black", linestyle="--", label="optimal path"),
               Line2D([], [], marker="o", linestyle="", markerfacecolor="none",
                      markeredgecolor="black", markersize=9, label="the episode's start"),
               Line2D([], [], marker="X", linestyle="", color="black", markeredgecolor="white",
                      markersize=8, label="its end")]
    if odometry:
        handles.insert(1, Line2D([], [], color="tab:red", linestyle=":",
                                 label="believed position (odometry, as localized)"))
    # As many legend columns as the figure's width holds (~1.9 in each, the longest label's),
    # so a figure of one or two panels wraps its legend instead of clipping it at both edges.
    width = fig.get_size_inches()[0]
    fig.legend(handles=handles, loc="outside lower center", fontsize=8, frameon=False,
               ncols=max(1, min(len(handles), int(width // LEGEND_COLUMN))))
    if title:
        fig.suptitle(title)
    return fig


def trial_title(world_name: str, budget: int, trial: int) -> str:
    return f"{world_name}, RB = {format_budget(budget)}, trial {trial}"
