"""The sweep's figures (PNG by default, or SVG or PDF; metres on the spatial axes).

- Fig. 5: each world with its optimal paths (A* of the planner) from starts 1-4.
- Fig. 6: box plots of the extra step ratio per episode and replay budget.
- Fig. 7: the episodes of the first trial of each budget, one panel per episode
  (:mod:`pcnav.report.trajectories`).
- The path matrix's strongest connection per cell and the value map after episode 1
  (and the replay phase that follows it).

Every plot function takes optional ``fig``/``ax`` and returns ``(fig, ax)``; nothing
calls ``plt.show()``. Figures are ``matplotlib.figure.Figure`` objects rendered by the
Agg canvas, so no GUI backend is ever touched.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import FixedLocator, FuncFormatter

from pcnav.report.plots import new_axes, plot_world, save_figure
from pcnav.report.sources import Trial, TrialKey, TrialStore, Worlds
from pcnav.report.tables import PAPER_ALIASES, format_budget, paper_value
from pcnav.report.trajectories import plot_episode_grid

BUDGET_COLORS = ("tab:gray", "tab:blue", "tab:orange", "tab:green", "tab:purple")

RATIO_LINEAR_UP_TO = 2.0
"""Fig. 6's y axis is linear over [0, 2] and logarithmic above."""
RATIO_TICKS = (0, 0.5, 1, 1.5, 2, 5, 10, 20, 50, 100, 200, 500, 1000, 2000, 5000)


def plot_extra_step_ratios(rows: Sequence[dict], world: str, fig: Figure | None = None,
                           ax: Any = None) -> tuple[Figure, Any]:
    """Fig. 6: extra step ratio per episode (x) for each budget (side by side boxes).

    ``rows``: episode rows (episodes.csv columns); only those of ``world`` are drawn.
    The paper's median is marked where the world is one of the paper's, and every
    capped episode (its ratio a lower bound) by a red triangle.
    """
    fig, ax = new_axes(fig, ax, (8.2, 4.2))
    rows = [r for r in rows if r["world"] == world]
    budgets = sorted({int(r["budget"]) for r in rows})
    episodes = sorted({int(r["episode"]) for r in rows})
    width = 0.8 / max(len(budgets), 1)
    with_paper = capped_any = False
    for b, budget in enumerate(budgets):
        offset = (b - (len(budgets) - 1) / 2) * width
        data = [[r["extra_step_ratio"] for r in rows
                 if int(r["budget"]) == budget and int(r["episode"]) == e] for e in episodes]
        color = BUDGET_COLORS[b % len(BUDGET_COLORS)]
        ax.boxplot(data, positions=[e + offset for e in episodes], widths=width * 0.85,
                   patch_artist=True, manage_ticks=False,
                   boxprops={"facecolor": color, "alpha": 0.55, "edgecolor": color},
                   medianprops={"color": "black", "linewidth": 1.5},
                   flierprops={"marker": ".", "markersize": 3, "markeredgecolor": color})
        ax.plot([], [], "s", color=color, alpha=0.55, markersize=10,
                label=f"RB = {format_budget(budget)}")
        capped = [(e + offset, r["extra_step_ratio"]) for e in episodes for r in rows
                  if int(r["budget"]) == budget and int(r["episode"]) == e
                  and bool(int(r["capped"]))]
        if capped:
            ax.plot(*zip(*capped, strict=True), "^", color="tab:red", markersize=6,
                    markerfacecolor="none", markeredgewidth=1.2, zorder=4)
            capped_any = True
        paper = [(e + offset, paper_value(world, e, budget)) for e in episodes]
        paper = [(x, v) for x, v in paper if v is not None]
        if paper:
            ax.plot(*zip(*paper, strict=True), "kx", markersize=8, markeredgewidth=2)
            with_paper = True
    if with_paper:
        ax.plot([], [], "kx", markersize=8, markeredgewidth=2, label="paper's median")
    if capped_any:
        ax.plot([], [], "^", color="tab:red", markersize=6, markerfacecolor="none",
                markeredgewidth=1.2, label="capped (a lower bound)")
    # Linear over [0, 2], where every median after replay lies, logarithmic above.
    ax.set_yscale("symlog", linthresh=RATIO_LINEAR_UP_TO, linscale=1.6)
    ax.set_ylim(bottom=0)
    top = ax.get_ylim()[1]
    ax.yaxis.set_major_locator(FixedLocator([v for v in RATIO_TICKS if v <= top]))
    ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    ax.yaxis.set_minor_locator(FixedLocator(np.arange(0.25, RATIO_LINEAR_UP_TO, 0.5)))
    ax.set_xticks(episodes, [f"episode {e}\n(start {e})" for e in episodes])
    ax.set_ylabel("extra step ratio  A/M - 1\n(linear up to 2, logarithmic above)")
    trials = len({(r["budget"], r["trial"]) for r in rows}) // max(len(budgets), 1)
    name = f"{world} ({PAPER_ALIASES[world]})" if world in PAPER_ALIASES else world
    ax.set_title(f"{name}: extra step ratio per episode, {trials} trials per budget")
    ax.grid(axis="y", alpha=0.3)
    ax.grid(axis="y", which="minor", alpha=0.12)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=9)  # clear of fliers
    return fig, ax


def plot_optimal_paths(world, paths: Sequence[np.ndarray], fig: Figure | None = None,
                       ax: Any = None) -> tuple[Figure, Any]:
    """Fig. 5: the world and the optimal path (K, 2) from each start (metres)."""
    fig, ax = new_axes(fig, ax)
    plot_world(world, fig=fig, ax=ax, paths=list(paths))
    ax.set_title(f"{world.name}: optimal paths (M actions)")
    return fig, ax


def plot_trajectories(trials: Sequence[Trial], world, optimal: Sequence[np.ndarray]) -> Figure:
    """Fig. 7: the episodes of each trial in ``trials``, one row per trial and
    one panel per episode; ``optimal``: the optimal path from each start."""
    return plot_episode_grid(
        world, [t.episodes for t in trials], optimal,
        row_labels=[f"RB = {format_budget(t.budget)}, trial {t.trial}" for t in trials],
        title=f"{world.name}: the episodes of one trial per replay budget")


def plot_strongest_connections(world, centres: np.ndarray, snapshot: dict,
                               threshold: float = 1e-4, fig: Figure | None = None,
                               ax: Any = None) -> tuple[Figure, Any]:
    """Each place cell's strongest outgoing path-matrix connection, as an arrow from its
    centre toward the connected cell's centre (only connections above ``threshold``)."""
    fig, ax = new_axes(fig, ax)
    plot_world(world, fig=fig, ax=ax)
    strongest = np.asarray(snapshot["strongest"])
    strength = np.asarray(snapshot["strength"], dtype=float)
    keep = (strongest >= 0) & (strength > threshold)
    src = centres[keep]
    dst = centres[strongest[keep]]
    if len(src):
        arrows = ax.quiver(src[:, 0], src[:, 1], dst[:, 0] - src[:, 0], dst[:, 1] - src[:, 1],
                           strength[keep], angles="xy", scale_units="xy", scale=1.0,
                           cmap="viridis", width=0.006, headwidth=3.5, zorder=4)
        fig.colorbar(arrows, ax=ax, label="connection strength", shrink=0.8)
    ax.set_title(f"strongest connections ({int(keep.sum())} cells)", fontsize=10)
    return fig, ax


def plot_value_map(world, centres: np.ndarray, value: np.ndarray, fig: Figure | None = None,
                   ax: Any = None) -> tuple[Figure, Any]:
    """The critic's weights V_i drawn at the place-cell centres (interpolated between)."""
    fig, ax = new_axes(fig, ax)
    mesh = ax.tripcolor(centres[:, 0], centres[:, 1], np.asarray(value, dtype=float),
                        shading="gouraud", cmap="YlGnBu", vmin=0.0, zorder=0)
    fig.colorbar(mesh, ax=ax, label="value V", shrink=0.8)
    plot_world(world, fig=fig, ax=ax)
    ax.set_title("value map", fontsize=10)
    return fig, ax


def write_figures(store: TrialStore, session: Worlds, specs: Sequence[TrialKey],
                  fig_dir: str | Path, fmt: str = "png", dpi: int = 110) -> list[Path]:
    """Write every figure of a sweep into ``fig_dir`` (``fmt``: png, svg or pdf, at ``dpi``
    dots per inch); returns their paths.

    ``store``: the sweep's results; ``session``: its worlds (place cells, optimal
    paths); ``specs``: its trials. Per world: Fig. 5, Fig. 6,
    Fig. 7 (the first trial of each budget) and the path matrix / value map after
    episode 1.
    """
    fig_dir = Path(fig_dir)
    fig_dir.mkdir(parents=True, exist_ok=True)
    cfg = session.cfg
    written = []

    def save(fig: Figure, name: str) -> None:
        path = fig_dir / f"{Path(name).stem}.{fmt}"
        save_figure(fig, path, dpi=dpi, fmt=fmt)
        written.append(path)

    paths_by_world = dict.fromkeys(s.world_path for s in specs)
    for world_path in paths_by_world:
        world = session.world(world_path)
        mine = [s for s in specs if s.world_path == world_path]
        budgets = sorted({s.budget for s in mine})
        first = {b: min(s.trial for s in mine if s.budget == b) for b in budgets}

        save(plot_optimal_paths(world, session.optimal_paths(world_path))[0],
             f"{world.name}_fig5_optimal_paths.png")

        rows = store.episode_rows([s.key for s in mine])
        save(plot_extra_step_ratios(rows, world.name)[0],
             f"{world.name}_fig6_extra_step_ratio.png")

        trials = [store.load_trial(world.name, b, first[b]) for b in budgets]
        save(plot_trajectories(trials, world, session.optimal_paths(world_path)),
             f"{world.name}_fig7_trajectories.png")

        centres = session.cells(world_path).centres
        fig = Figure(figsize=(9.0, 4.8 * len(budgets)), layout="constrained")
        fig.get_layout_engine().set(w_pad=0.08, wspace=0.06)
        FigureCanvasAgg(fig)
        grid = np.atleast_2d(fig.subplots(len(budgets), 2))
        for trial, (ax_c, ax_v) in zip(trials, grid, strict=True):
            plot_strongest_connections(world, centres, trial.snapshot, cfg.replay.threshold,
                                       fig=fig, ax=ax_c)
            plot_value_map(world, centres, trial.snapshot["value"], fig=fig, ax=ax_v)
            label = f"RB = {format_budget(trial.budget)}, trial {trial.trial}, after episode 1"
            ax_c.set_title(f"{label}\n{ax_c.get_title()}", fontsize=10)
            ax_v.set_title(f"{label}\n{ax_v.get_title()}", fontsize=10)
            ax_v.set_ylabel("")  # the row's y label is the left panel's, clear of its colour bar
        save(fig, f"{world.name}_path_matrix_value.png")
    return written
