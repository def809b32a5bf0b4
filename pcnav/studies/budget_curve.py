"""The budget curve: median extra step ratio of episodes 2-4 against the replay budget,
one line per replay strategy.

A budget-curve config is an ordinary experiment config whose ``[replay] strategies``
lists the strategies to compare (empty: every strategy). Each strategy is one
ordinary, resumable sweep (``pcnav.experiment.run_sweep``) into ``OUT/<strategy>/``
with ``[replay] strategy`` set to it, so every stored result keeps the identity
checks of ``pcnav run``; trials of different strategies share their seeds (common
random numbers: episode 1 is the same for every strategy). Then, from whatever is
stored in those folders:

- ``budget_curve.csv`` / ``budget_curve.md``: per world, strategy and budget, the
  median extra step ratio of episodes 2-4 (starts 2-4 pooled) with its quartiles,
  the number of episodes and how many were capped;
- ``budget_curve.png``: one panel per world, median against budget (log axis; budget
  0 drawn at the left edge), one line per strategy with its interquartile band.

The study keeps the study contract (:data:`BUDGET_CURVE`, pcnav.studies.contract: run
with ``run_study``, tabulated with ``write_study``); the command line is ``pcnav
budget-curve`` (pcnav.cli.budget_curve).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pcnav.config import STRATEGIES, Config
from pcnav.experiment.store import ResultStore
from pcnav.report.tables import format_budget, group_rows, quartiles
from pcnav.studies.contract import Study, StudyFolder

NEAR_OPTIMAL = 0.5
"""The reading's threshold: median extra step ratio at or below this is near-optimal."""

READING_THRESHOLDS = (NEAR_OPTIMAL, 1.0)
"""The table's "smallest RB with median <= x" columns: near-optimal, and within twice
the optimal path (the coarser mark, for strategies that never get near-optimal)."""

COLUMNS = ("world", "strategy", "budget", "median", "q1", "q3", "episodes", "capped")


def strategies_of(cfg: Config) -> list[str]:
    return list(cfg.replay.strategies) or list(STRATEGIES)


def strategy_config(cfg: Config, strategy: str) -> Config:
    return cfg.replace("replay", strategy=strategy, strategies=[])


def curve_rows(folder: StudyFolder) -> list[dict]:
    """The table: one row per world x strategy x budget stored in the folder."""
    rows, strategies = [], folder.variants
    for strategy in strategies:
        database = Path(folder.path) / strategy / "results.sqlite"
        if not database.is_file():
            continue
        store = ResultStore.read(database)
        try:
            episodes = [r for r in store.episode_rows() if r["episode"] >= 2]
        finally:
            store.close()
        groups = group_rows(episodes, lambda r: (r["world"], int(r["budget"])))
        for (world, budget), group in groups.items():
            q1, median, q3 = quartiles(r["extra_step_ratio"] for r in group)
            rows.append({"world": world, "strategy": strategy, "budget": budget,
                         "median": median, "q1": q1, "q3": q3,
                         "episodes": len(group), "capped": sum(bool(r["capped"]) for r in group)})
    return sorted(rows, key=lambda r: (r["world"], strategies.index(r["strategy"]), r["budget"]))


def smallest_budget_within(rows: list[dict], world: str, strategy: str,
                           threshold: float = NEAR_OPTIMAL) -> int | None:
    """The smallest budget whose median is <= threshold (None: never reached)."""
    budgets = [r["budget"] for r in rows if (r["world"], r["strategy"]) == (world, strategy)
               and r["median"] <= threshold]
    return min(budgets) if budgets else None


def curve_markdown(rows: list[dict], folder: StudyFolder | None = None) -> str:
    budgets = sorted({r["budget"] for r in rows})
    lines = []
    for world in dict.fromkeys(r["world"] for r in rows):
        lines += [f"**{world}** (episodes 2-4; median [Q1, Q3], capped episodes in brackets)",
                  "", "| strategy | " + " | ".join(f"RB={format_budget(b)}" for b in budgets)
                  + "".join(f" | smallest RB with median <= {x}" for x in READING_THRESHOLDS)
                  + " |", "|---" * (len(budgets) + 1 + len(READING_THRESHOLDS)) + "|"]
        for strategy in dict.fromkeys(r["strategy"] for r in rows if r["world"] == world):
            cells = {r["budget"]: r for r in rows
                     if (r["world"], r["strategy"]) == (world, strategy)}
            text = []
            for b in budgets:
                r = cells.get(b)
                text.append("-" if r is None else f"{r['median']:.2f} [{r['q1']:.2f}, "
                            f"{r['q3']:.2f}]" + (f" ({r['capped']})" if r["capped"] else ""))
            for x in READING_THRESHOLDS:
                best = smallest_budget_within(rows, world, strategy, x)
                text.append("never" if best is None else format_budget(best))
            lines.append(f"| {strategy} | " + " | ".join(text) + " |")
        lines.append("")
    return "\n".join(lines)


def plot_budget_curve(rows: list[dict], world: str, folder: StudyFolder | None = None,
                      fig=None, ax=None):
    """Median extra step ratio against budget for one world, with interquartile bands."""
    from matplotlib.ticker import NullLocator

    from pcnav.report.plots import label_log_ratio_axis, new_axes

    fig, ax = new_axes(fig, ax, size=(6.0, 4.2))
    positive = sorted({r["budget"] for r in rows if r["budget"] > 0}) or [1000]
    zero_at = positive[0] / 10  # where budget 0 is drawn on the log axis
    for k, strategy in enumerate(dict.fromkeys(r["strategy"] for r in rows)):
        line = [r for r in rows if (r["world"], r["strategy"]) == (world, strategy)]
        if not line:
            continue
        x = np.array([r["budget"] or zero_at for r in line], dtype=float)
        color = f"C{k}"
        ax.plot(x, [r["median"] for r in line], "o-", color=color, label=strategy, markersize=4)
        ax.fill_between(x, [r["q1"] for r in line], [r["q3"] for r in line], color=color,
                        alpha=0.15, linewidth=0)
    ax.axhline(NEAR_OPTIMAL, color="grey", linestyle=":", linewidth=1,
               label=f"near-optimal (<= {NEAR_OPTIMAL})")
    ax.set_xscale("log")
    ax.set_yscale("log")
    label_log_ratio_axis(ax.yaxis)
    ticks = [zero_at] + positive
    ax.set_xticks(ticks, ["0"] + [format_budget(b) for b in positive])
    ax.xaxis.set_minor_locator(NullLocator())  # no scale between 0 and the first budget
    ax.set_xlabel("replay budget RB (events between two episodes)")
    ax.set_ylabel("extra step ratio, episodes 2-4 (median, IQR)")
    ax.set_title(world)
    ax.legend(fontsize=7)
    return fig, ax


BUDGET_CURVE = Study("budget_curve", "strategies", COLUMNS, strategies_of, strategy_config,
                     curve_rows, curve_markdown, plot_budget_curve)
"""The budget curve, as the study contract has it."""
