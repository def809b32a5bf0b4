"""Figures that compose: every function takes an optional ``fig``/``ax`` and returns
``(fig, ax)``; nothing calls ``plt.show()`` and nothing touches pyplot's global state
(figures are made with the Agg canvas). Axes are in metres.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Polygon

from pcnav.files import atomic_path

PATH_COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red")
"""One colour per start (episodes 1-4)."""


def new_axes(fig: Figure | None = None, ax: Any = None,
             size: tuple[float, float] = (4.4, 5.4)) -> tuple[Figure, Any]:
    """The given axes, or new axes on ``fig`` (or on a new Agg figure of ``size`` inches)."""
    if ax is not None:
        return ax.figure, ax
    if fig is None:
        fig = Figure(figsize=size, layout="constrained")
        FigureCanvasAgg(fig)
    return fig, fig.add_subplot()


LOG_RATIO_TICKS = (0.02, 0.05, 0.1, 0.2, 0.5, 1, 2, 5, 10, 20, 50, 100, 200, 500, 1000)
"""The labelled ticks of a logarithmic extra-step-ratio axis (1-2-5 steps)."""


def label_log_ratio_axis(axis) -> None:
    """Label a log extra-step-ratio axis (``ax.yaxis``) at LOG_RATIO_TICKS as plain
    numbers, so that the values between 0.2 and 5, where medians after replay lie, read."""
    from matplotlib import ticker

    axis.set_major_locator(ticker.FixedLocator(LOG_RATIO_TICKS))
    axis.set_major_formatter(ticker.FuncFormatter(lambda v, _: f"{v:g}"))
    axis.set_minor_formatter(ticker.NullFormatter())


def plot_world(world, *, fig: Figure | None = None, ax: Any = None,
               paths: list[np.ndarray] | None = None,
               cells: np.ndarray | None = None,
               gaps: np.ndarray | None = None) -> tuple[Figure, Any]:
    """Draw a world: arena, wall boxes, starts (numbered), goal region, and optionally
    ``paths`` (list of (K, 2) positions, one per start, m), place-cell ``cells``
    ((N, 2) centres, or (N, 3) x, y, r to draw the fields too) and ``gaps`` ((G, 4)
    segments across the gaps too narrow for the body, :func:`pcnav.geometry.narrow_gaps`).
    Returns (fig, ax)."""
    from pcnav.geometry import wall_edges

    fig, ax = new_axes(fig, ax)
    x0, x1, y0, y1 = world.arena
    if cells is not None:
        cells = np.asarray(cells, dtype=float)
        if cells.shape[1] >= 3:
            for x, y, r in cells[:, :3]:
                ax.add_patch(Circle((x, y), r, fill=False, color="tab:purple",
                                    linewidth=0.3, alpha=0.25, zorder=1))
        ax.plot(cells[:, 0], cells[:, 1], ".", color="tab:purple", markersize=2.5,
                alpha=0.6, zorder=1, label="place cells")
    boxes = wall_edges(world.segments(), world.wall_thickness).reshape(4, -1, 4)
    for k in range(boxes.shape[1]):
        corners = boxes[:, k, :2]  # the four corners in order round the box
        ax.add_patch(Polygon(corners, closed=True, facecolor="black", edgecolor="black",
                             linewidth=1.5 if k >= 4 else 2.0, zorder=3))
    for k, (ax_, ay, bx, by) in enumerate(np.asarray(gaps if gaps is not None else [])):
        ax.plot([ax_, bx], [ay, by], linestyle=(0, (1.5, 1)), color="tab:gray", linewidth=2.5,
                zorder=3, label=None if k else "gap too narrow for the body")
    ax.add_patch(Circle(tuple(world.goal), world.goal_radius, color="gold", alpha=0.6,
                        zorder=2, label="goal region"))
    ax.plot(*world.goal, "*", color="darkgoldenrod", markersize=12, zorder=5)
    for k, path in enumerate(paths or []):
        path = np.asarray(path)
        ax.plot(path[:, 0], path[:, 1], "-", color=PATH_COLORS[k % 4], linewidth=1.8,
                zorder=4, label=f"start {k + 1}: {len(path) - 1} actions")
    for k, (x, y) in enumerate(world.starts):
        color = PATH_COLORS[k % 4]
        ax.plot(x, y, "o", color=color, markeredgecolor="black", markersize=8, zorder=6)
        ax.annotate(str(k + 1), (x, y), xytext=(0, 7), textcoords="offset points",
                    ha="center", fontsize=9, weight="bold", zorder=6)
    pad = 0.05
    ax.set_xlim(x0 - pad, x1 + pad)
    ax.set_ylim(y0 - pad, y1 + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(world.name)
    if paths or cells is not None:
        ax.legend(loc="upper center", fontsize=7, ncols=2, bbox_to_anchor=(0.5, -0.11),
                  frameon=False)
    return fig, ax


def legend_below(fig: Figure, handles: list, labels: list[str], most: int = 4) -> Any:
    """One legend under the panels, in as many columns (at most ``most``) as the
    figure's width holds, so that a one-panel figure wraps its legend, not clips it."""
    for ncols in range(max(1, min(most, len(labels))), 0, -1):
        legend = fig.legend(handles, labels, loc="outside lower center", ncols=ncols,
                            fontsize=8, frameon=False)
        fig.canvas.draw()
        if ncols == 1 or legend.get_window_extent().width <= fig.bbox.width:
            return legend
        legend.remove()


def save_figure(fig: Figure, path: str | Path, dpi: int = 150, fmt: str | None = None) -> None:
    """Write ``fig`` to ``path`` atomically, in format ``fmt`` (default: from the suffix)."""
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=dpi, format=fmt or Path(path).suffix.lstrip(".").lower() or None)
