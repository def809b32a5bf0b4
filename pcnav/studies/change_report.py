"""The change study's table and figure (pcnav.studies.change), from the units stored in
its folder's ``units.sqlite``: only the units the config plans are read (a pair whose
world files changed under the same names has new units).

- :func:`change_rows`: one row per episode after the change (:data:`COLUMNS`);
- :func:`change_markdown`: per change and variant, the median extra step ratio of every
  episode since the change, how many trials had stale connections at the change, and
  the first episode whose median is back within 1.5 x B's optimum;
- :func:`change_figure`: per change, the median extra step ratio against the episodes
  since the change, one line per strategy with its interquartile band; one panel per
  familiarity and O_ij rule the config compares.
"""

from __future__ import annotations

import numpy as np

from pcnav.experiment.change import cycled
from pcnav.experiment.units import UNITS_FILE, UnitStore
from pcnav.report.tables import format_budget, group_rows, quartiles
from pcnav.studies.change_config import PATH_MATRIX_FREE, ChangeUnit, Variant, plan_units
from pcnav.studies.contract import StudyFolder

COLUMNS = ("change", "strategy", "budget", "trial", "episode_since_change", "extra_step_ratio",
           "capped", "contacts", "stale_connections", "familiarity", "inhibitor", "start",
           "actions", "optimal_actions", "stale_at_change")
"""change.csv's columns: one row per episode after the change."""

WITHIN = 0.5
"""Back within 1.5 x B's optimum: an extra step ratio A / M - 1 of at most this."""

BLOCKED_SHARE = 0.9
"""A blocked route counts when this share of its trials has stale connections at the change."""

RATIO_FLOOR = 0.02
"""The figure's log axis draws a median or quartile below this at it (an optimal episode's 0)."""


def stored(folder: StudyFolder) -> list[tuple[ChangeUnit, dict]]:
    """(unit, result) of every unit of the config's plan stored in the folder, in plan order."""
    path = folder.path / UNITS_FILE
    if not path.is_file():
        return []
    with UnitStore.read(path) as store:
        results = {r.name: r.result for r in store.results()}
    return [(u, results[u.name]) for u in plan_units(folder.cfg, folder.section)
            if u.name in results]


def change_rows(folder: StudyFolder) -> list[dict]:
    """One row per episode after the change of every stored unit."""
    rows = []
    for unit, result in stored(folder):
        for e in result["episodes"]:
            if e["since_change"] < 1:
                continue
            rows.append({"change": unit.change, "strategy": unit.strategy, "budget": unit.budget,
                         "trial": unit.trial, "episode_since_change": e["since_change"],
                         "extra_step_ratio": e["extra_step_ratio"], "capped": int(e["capped"]),
                         "contacts": e["contacts"], "stale_connections": e["stale_connections"],
                         "familiarity": int(unit.familiarity), "inhibitor": unit.inhibitor,
                         "start": e["start"], "actions": e["actions"],
                         "optimal_actions": e["optimal_actions"],
                         "stale_at_change": result["stale_at_change"]})
    return rows


def _key(row: dict) -> tuple:
    return (row["strategy"], bool(row["familiarity"]), row["inhibitor"], row["budget"])


def back_within(medians: list[float], threshold: float = WITHIN) -> int | None:
    """The first episode since the change (1-based) whose median is <= threshold."""
    return next((k + 1 for k, m in enumerate(medians) if m <= threshold), None)


def _medians(rows: list[dict]) -> list[tuple[float, float, float, int]]:
    """(q1, median, q3, capped) per episode since the change."""
    out = []
    for _, group in sorted(group_rows(rows, lambda r: r["episode_since_change"]).items()):
        out.append((*quartiles(r["extra_step_ratio"] for r in group),
                    sum(r["capped"] for r in group)))
    return out


def change_markdown(rows: list[dict], folder: StudyFolder) -> str:
    """Per change, one line per variant and budget."""
    study = folder.section
    before: dict[tuple, list[float]] = {}
    for unit, result in stored(folder):
        last = [e for e in result["episodes"] if e["since_change"] == 0][-1]
        before.setdefault((unit.change, unit.strategy, unit.familiarity, unit.inhibitor,
                           unit.budget), []).append(last["extra_step_ratio"])
    section = study.section
    after = section.after
    lines = [f"Extra step ratio A / M - 1 of each episode after the change, M the optimum "
             f"of the world after it (B); median over trials, capped episodes in brackets. "
             f"Episodes: {section.before} on A from starts "
             f"{', '.join(map(str, cycled(section.starts_before, section.before)))}, then "
             f"{after} on B from starts "
             f"{', '.join(map(str, cycled(section.starts_after, after)))}, a "
             "replay phase of RB events after each but the last. *stale*: trials whose "
             "path matrix holds connections above the replay threshold through B's new "
             f"walls at the change; *within 1.5x*: the first episode since the change whose "
             f"median is <= {WITHIN}.", ""]
    for pair in study.pairs:
        mine = [r for r in rows if r["change"] == pair.name]
        if not mine:
            continue
        added = len(np.asarray(pair.b.walls).reshape(-1, 4)) - len(
            np.asarray(pair.a.walls).reshape(-1, 4))
        kind = ("added" if added > 0 else "removed") if added else "moved"
        kind = f"{'wall' if abs(added) == 1 else 'walls'} {kind}"
        trials = {(r["strategy"], r["familiarity"], r["inhibitor"], r["budget"], r["trial"]):
                  r["stale_at_change"] for r in mine}
        share = sum(s > 0 for s in trials.values()) / len(trials)
        lines += [f"**{pair.name}** ({pair.a.name} with {abs(added) or 'its'} {kind}): stale "
                  f"connections at the change in {share:.0%} of its {len(trials)} trials"
                  + ("" if added <= 0 else " (a blocked route counts: yes)"
                     if share >= BLOCKED_SHARE else " (a blocked route counts: no, under "
                     f"{BLOCKED_SHARE:.0%})"), "",
                  "| strategy | RB | trials | stale | last on A | "
                  + " | ".join(str(k) for k in range(1, after + 1))
                  + " | contacts | within 1.5x |",
                  "|---" * (after + 7) + "|"]
        for key, group in group_rows(mine, _key).items():
            episodes = _medians(group)
            n = len({r["trial"] for r in group})
            stale = sum(trials[(*key, t)] > 0 for t in {r["trial"] for r in group})
            last = before.get((pair.name, *key), [])
            cells = [f"{m:.2f}" + (f" ({c})" if c else "") for _, m, _, c in episodes]
            first = back_within([m for _, m, _, _ in episodes])
            lines.append(f"| {Variant(*key[:3]).label} | {format_budget(key[3])} | {n} | "
                         f"{stale}/{n} | "
                         + (f"{np.median(last):.2f}" if last else "-") + " | "
                         + " | ".join(cells) + f" | {sum(r['contacts'] for r in group)} | "
                         + ("never" if first is None else str(first)) + " |")
        lines.append("")
    return "\n".join(lines)


def _combos(rows: list[dict]) -> list[tuple[bool, str]]:
    """The (familiarity, O_ij rule) pairs the rows compare, in plan order: those of the
    strategies that replay a path matrix (or, if none does, of every strategy)."""
    varied = [r for r in rows if r["strategy"] not in PATH_MATRIX_FREE] or rows
    return list(dict.fromkeys((bool(r["familiarity"]), r["inhibitor"]) for r in varied))


def change_figure(rows: list[dict], folder: StudyFolder | None = None):
    """A panel per change (a row) and per familiarity and O_ij rule (a column): the median
    extra step ratio against the episodes since the change, one line per strategy (and
    budget) with its interquartile band; 'none' in every panel, 'experience' in those of
    its familiarity."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from pcnav.report.plots import label_log_ratio_axis

    changes = list(dict.fromkeys(r["change"] for r in rows))
    combos = _combos(rows)
    lines = list(dict.fromkeys((r["strategy"], r["budget"]) for r in rows))
    several = len({b for _, b in lines if b}) > 1
    fig = Figure(figsize=(4.4 * len(combos), 3.4 * len(changes) + 0.8), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(len(changes), len(combos), squeeze=False, sharex=True, sharey=True)
    episodes = max(r["episode_since_change"] for r in rows)
    for i, change in enumerate(changes):
        for j, (familiarity, inhibitor) in enumerate(combos):
            ax = axes[i][j]
            for n, (strategy, budget) in enumerate(lines):
                group = [r for r in rows if r["change"] == change
                         and (r["strategy"], r["budget"]) == (strategy, budget)
                         and (strategy == "none" or bool(r["familiarity"]) == familiarity)
                         and (strategy in PATH_MATRIX_FREE or r["inhibitor"] == inhibitor)]
                if not group:
                    continue
                q = np.maximum(np.array(_medians(group))[:, :3], RATIO_FLOOR)
                x = np.arange(1, len(q) + 1)
                ax.plot(x, q[:, 1], "o-", color=f"C{n}", markersize=3, label=strategy + (
                    f" (RB {format_budget(budget)})" if several and budget else ""))
                ax.fill_between(x, q[:, 0], q[:, 2], color=f"C{n}", alpha=0.12, linewidth=0)
            ax.axhline(WITHIN, color="grey", linestyle=":", linewidth=1,
                       label=f"within 1.5x of B's optimum (<= {WITHIN})")
            ax.set_yscale("log")
            label_log_ratio_axis(ax.yaxis)
            ax.set_xticks(range(1, episodes + 1))
            ax.set_title(f"{change}: O_ij {'recomputed' if inhibitor == 'recompute' else 'kept'}"
                         f", familiarity {'on' if familiarity else 'off'}", fontsize=9)
            if i == len(changes) - 1:
                ax.set_xlabel("episode since the change")
            if j == 0:
                ax.set_ylabel("extra step ratio (median, IQR)")
    budgets = ", ".join(format_budget(b) for b in sorted({r["budget"] for r in rows}))
    seen: dict[tuple, set] = {}
    for r in rows:
        seen.setdefault((r["change"], *_key(r)), set()).add(r["trial"])
    trials = max(map(len, seen.values()))
    fig.suptitle(f"Extra step ratio against the optimum of the world after the change "
                 f"(RB {budgets}; up to {trials} trials per line)", fontsize=10)
    handles: dict = {}
    for ax in axes.flat:
        handles.update(zip(*reversed(ax.get_legend_handles_labels()), strict=True))
    fig.legend(handles.values(), handles.keys(), loc="outside lower center",
               ncols=min(4, len(handles)), fontsize=8, frameon=False)
    return fig
