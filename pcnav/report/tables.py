"""Table I: median extra step ratio (and interquartile range) per world:start x budget.

The paper's values (docs/model.md section 6) stand beside ours for the paper's mazes
M000, M104 and M204; the authors' ``open.xml`` loads under the name ``open`` and
stands for M000.
"""

from __future__ import annotations

import csv
from collections.abc import Callable, Hashable, Iterable, Sequence
from pathlib import Path
from typing import TypeVar

import numpy as np

from pcnav.files import atomic_path

PAPER_TABLE1: dict[str, dict[int, tuple[float, float, float, float]]] = {
    "M000": {0: (11.750, 10.338, 13.174, 27.577), 16_000_000: (11.765, 1.054, 0.609, 0.308)},
    "M104": {0: (10.906, 8.297, 13.609, 22.308), 16_000_000: (11.656, 1.698, 0.913, 0.885)},
    "M204": {0: (17.406, 15.189, 17.957, 29.154), 16_000_000: (10.719, 3.257, 1.652, 1.461)},
}
"""The paper's Table I: median extra step ratio by maze, replay budget and start 1-4."""

PAPER_ALIASES = {"open": "M000"}
"""World names that stand for one of the paper's mazes."""

Row = TypeVar("Row")
Key = TypeVar("Key", bound=Hashable)

TABLE_COLUMNS = ("world", "start", "budget", "trials", "median", "q1", "q3", "iqr",
                 "capped", "paper")
"""The columns of table1.csv."""


def paper_value(world: str, start: int, budget: int) -> float | None:
    """The paper's median for this maze, start (1-4) and budget, if it reports one."""
    table = PAPER_TABLE1.get(PAPER_ALIASES.get(world, world), {}).get(int(budget))
    if table is None or not 1 <= start <= len(table):
        return None
    return table[start - 1]


def _ordered(values: Iterable, order: Sequence | None) -> list:
    values = set(values)
    first = [v for v in dict.fromkeys(order or ()) if v in values]
    return first + sorted(values - set(first))


def group_rows(rows: Iterable[Row], key: Callable[[Row], Key]) -> dict[Key, list[Row]]:
    """Rows grouped by ``key(row)``, the groups in the order their first row comes."""
    groups: dict[Key, list[Row]] = {}
    for row in rows:
        groups.setdefault(key(row), []).append(row)
    return groups


def quartiles(values: Iterable[float]) -> tuple[float, float, float]:
    """(Q1, median, Q3) of ``values`` (numpy's linear interpolation)."""
    q1, median, q3 = np.percentile(np.asarray(list(values), dtype=float), [25, 50, 75])
    return float(q1), float(median), float(q3)


def summarize(rows: Iterable[dict], worlds: Sequence[str] | None = None) -> list[dict]:
    """One summary per (world, start, budget) of episode rows.

    Returns dicts with the keys of TABLE_COLUMNS: ``trials`` episodes summarised,
    ``median``, quartiles ``q1``/``q3`` (numpy's linear interpolation) and ``iqr`` of
    the extra step ratio, ``capped`` episodes, ``paper`` (None when not one of the
    paper's). Ordered by world (``worlds`` first, in that order, then by name), start,
    budget.
    """
    groups = group_rows(rows, lambda r: (r["world"], int(r["start"]), int(r["budget"])))
    world_order = _ordered({w for w, _, _ in groups}, worlds)
    summaries = []
    for key in sorted(groups, key=lambda k: (world_order.index(k[0]), k[1], k[2])):
        world, start, budget = key
        q1, median, q3 = quartiles(r["extra_step_ratio"] for r in groups[key])
        summaries.append({
            "world": world, "start": start, "budget": budget, "trials": len(groups[key]),
            "median": median, "q1": q1, "q3": q3, "iqr": q3 - q1,
            "capped": sum(bool(r["capped"]) for r in groups[key]),
            "paper": paper_value(world, start, budget)})
    return summaries


def format_budget(budget: int) -> str:
    """16000000 -> '16e6', 1000 -> '1e3', 0 -> '0', 1500 -> '1500'."""
    if budget == 0:
        return "0"
    exponent = len(str(budget)) - len(str(budget).rstrip("0"))
    if exponent < 3:
        return str(budget)
    return f"{budget // 10 ** exponent}e{exponent}"


def cap_words(cap: int, per_optimum: float = 0.0) -> str:
    """The cap as a table says it: '4000 actions (protocol.max_actions)', or with
    ``per_optimum`` > 0 (protocol.cap_per_optimum) 'max(4000, 75 x the start's optimum)
    actions (...)'."""
    if per_optimum <= 0.0:
        return f"{cap} actions (protocol.max_actions)"
    return (f"max({cap}, {per_optimum:g} x the start's optimum) actions "
            "(protocol.max_actions, protocol.cap_per_optimum)")


def capped_note(cap: int | None, per_optimum: float = 0.0) -> str:
    """What 'capped' means in a table: an episode stopped at the cap before the goal;
    cap, per_optimum: as :func:`cap_words`."""
    if cap is None:
        return ""
    return (f"; capped: episodes stopped at the cap of {cap_words(cap, per_optimum)} "
            "before the goal, their ratio a lower bound")


def table1_markdown(summaries: Sequence[dict], cap: int | None = None,
                    per_optimum: float = 0.0, budget_note: str = "") -> str:
    """Table I as markdown: a row per world:start, per budget ours (median, IQR) and,
    for a budget where the paper reports a value for some row, the paper's; ``cap``,
    ``per_optimum``: the episodes' step cap (:func:`cap_words`), named in the note;
    ``budget_note``: what the budgets are, after the note's definition of RB (e.g. how
    they follow each world)."""
    budgets = sorted({s["budget"] for s in summaries})
    with_paper = {s["budget"] for s in summaries if s["paper"] is not None}
    cells = {(s["world"], s["start"], s["budget"]): s for s in summaries}
    rows = _ordered({(s["world"], s["start"]) for s in summaries},
                    [(s["world"], s["start"]) for s in summaries])
    header = ["world:start"]
    for b in budgets:
        header.append(f"RB={format_budget(b)} median [Q1, Q3]")
        if b in with_paper:
            header.append(f"RB={format_budget(b)} paper")
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for world, start in rows:
        line = [f"{world}:{start}"]
        for b in budgets:
            s = cells.get((world, start, b))
            if s is None:
                line += [""] * (1 + (b in with_paper))
                continue
            capped = f", {s['capped']} capped" if s["capped"] else ""
            line.append(f"{s['median']:.3f} [{s['q1']:.3f}, {s['q3']:.3f}] "
                        f"(n={s['trials']}{capped})")
            if b in with_paper:
                line.append("" if s["paper"] is None else f"{s['paper']:.3f}")
        lines.append("| " + " | ".join(line) + " |")
    note = ("Median extra step ratio A/M - 1 over trials, with its interquartile range; "
            "RB = replay events between two episodes" + budget_note
            + capped_note(cap, per_optimum))
    note += "; 'paper': Table I of Hamilton et al." if with_paper else "."
    return "\n".join(lines) + "\n\n" + note + "\n"


def write_rows(rows: Sequence[dict], columns: Sequence[str], csv_path: Path, md_path: Path,
               markdown: str) -> None:
    """A table as CSV (``columns`` of ``rows``; None as empty) and as markdown, each whole."""
    with atomic_path(csv_path) as tmp, tmp.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle, lineterminator="\n")
        writer.writerow(columns)
        for row in rows:
            writer.writerow(["" if row[c] is None else row[c] for c in columns])
    with atomic_path(md_path) as tmp:
        tmp.write_text(markdown, encoding="utf-8")


RUN_FILES = ("episodes.csv", "config.toml", "results.sqlite", "trajectories.csv")
"""The files of a results folder besides its table (trajectories.csv: ``pcnav export``)."""


def table_name(worlds: Iterable[str], experiment: str) -> str:
    """``table1`` when every world is one of the paper's mazes (the table is then the
    paper's Table I), else the experiment's name; ``<name>_table`` when NAME.csv or
    NAME.md would be one of the folder's other files (RUN_FILES, pcnav's hidden ones)."""
    if all(PAPER_ALIASES.get(w, w) in PAPER_TABLE1 for w in worlds):
        return "table1"
    clash = {f"{experiment}.csv", f"{experiment}.md"} & set(RUN_FILES)
    return f"{experiment}_table" if clash or experiment.startswith(".pcnav") else experiment


def write_table1(rows: Iterable[dict], out_dir: str | Path,
                 worlds: Sequence[str] | None = None, name: str = "table1",
                 cap: int | None = None, per_optimum: float = 0.0,
                 budget_note: str = "") -> tuple[Path, Path]:
    """Write NAME.md and NAME.csv (the Table I layout) into ``out_dir``; returns both
    paths. cap, per_optimum, budget_note: as in :func:`table1_markdown`."""
    out_dir = Path(out_dir)
    summaries = summarize(rows, worlds)
    md_path, csv_path = out_dir / f"{name}.md", out_dir / f"{name}.csv"
    write_rows(summaries, TABLE_COLUMNS, csv_path, md_path,
               table1_markdown(summaries, cap, per_optimum, budget_note))
    return md_path, csv_path


def summary_line(world: str, budget: int, rows: Sequence[dict]) -> str:
    """One line for a finished world x budget: trials, medians per start, capped episodes."""
    by_start = summarize(rows)
    starts = [s["start"] for s in by_start]
    label = f"start {starts[0]}" if len(starts) == 1 else f"starts {starts[0]}-{starts[-1]}"
    medians = " / ".join(f"{s['median']:.2f}" for s in by_start)
    trials = len({r["trial"] for r in rows})
    capped = sum(bool(r["capped"]) for r in rows)
    return (f"{world} RB={format_budget(budget)}: {trials} trials, median extra step ratio "
            f"{label}: {medians}; {capped}/{len(rows)} episodes capped")
