"""The generalization study: the learner on a suite of worlds nobody tuned it for.

A generalization config is an ordinary experiment config whose ``[protocol] worlds`` is a
world suite (``pcnav world suite``). The study runs it under each of the replay rules of
:data:`RULES` (the paper's, the actor bound, the familiarity rule), one ordinary,
resumable sweep per rule into ``OUT/<rule>/``; rules share their trial seeds. The rules
differ only after a replay phase, so RB = 0 runs once, under the first rule asked for
(the paper's, unless ``--rule`` names others). Worlds are grouped in classes: a
structured suite's (``pcnav world suite --structured``, worlds named KIND-scaleK-I) by
kind and arena size, any other world by its clutter class (wall count x wall length).
Then, from whatever is stored:

- ``generalization.csv`` / ``.md``: per rule, budget and class, the median extra step
  ratio of episodes 2-4 with its quartiles, the capped share, the episodes capped or
  above an extra step ratio of 50 (:data:`LOST`), and the wall contacts, then the same
  pooled over the suite;
- ``generalization.png``: the median and the capped share per class, one marker per rule.

The study keeps the study contract (:func:`generalization_study`, pcnav.studies.contract:
run with ``run_study``, tabulated with ``write_study``); its variants are the rules, and
its figure is drawn whole (``figure``: two panels per class).

    pcnav generalization experiments/generalization.toml [--out DIR] [--workers N]
        [--trials N] [--rule R]... [--set section.key=value]... [--tables-only]
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from pcnav.config import Config, world_file
from pcnav.errors import ConfigError
from pcnav.experiment.store import ResultStore
from pcnav.report.tables import cap_words, format_budget, group_rows, quartiles
from pcnav.sim.world import load_world
from pcnav.studies.contract import Study

RULES: dict[str, dict[tuple[str, str], object]] = {
    "paper": {("replay", "actor_bound"): 0.0, ("learning", "familiarity"): False},
    "actor-bound": {("replay", "actor_bound"): 10.0, ("learning", "familiarity"): False},
    "familiarity": {("replay", "actor_bound"): 0.0, ("learning", "familiarity"): True},
}
"""The replay rules compared: the config keys each sets (everything else is the config's)."""

CONFIG_RULE = "config"
"""The rule ``--rule config`` names: the config's own settings, none overridden (e.g.
navigate_dynamic.toml's actor bound with familiarity); run only when asked for."""

COLUMNS = ("rule", "budget", "clutter", "walls", "wall_length", "worlds", "episodes",
           "capped", "capped_share", "lost", "contacts", "median", "q1", "q3")

LOST = 50.0
"""An episode of extra step ratio above this counts with the capped ones in ``lost``,
whatever the config's cap (a cap that follows the world can be far above 4000)."""

STRUCTURED_NAME = re.compile(r"^(?P<kind>[a-z][a-z-]*)-scale(?P<scale>\d+)-\d+$")
"""The names ``pcnav world suite --structured`` gives its worlds: KIND-scaleK-I."""

FLOOR = 0.02
"""The figure's lowest extra step ratio (a log axis has no 0)."""

ALL = "all"
"""The clutter label of the rows pooled over the whole suite."""


def rules_of(names: list[str] | None) -> list[str]:
    """The rules to run: ``names`` (checked) or every rule of :data:`RULES`."""
    for name in names or ():
        if name not in RULES and name != CONFIG_RULE:
            raise ConfigError(f"--rule {name!r}: expected one of {', '.join(RULES)} or "
                              f"{CONFIG_RULE}")
    return list(names or RULES)


def rule_config(cfg: Config, rule: str, first: bool) -> Config:
    """The ordinary config of one rule; only the first rule run keeps RB = 0."""
    for (section, key), value in RULES.get(rule, {}).items():
        cfg = cfg.replace(section, **{key: value})
    if not first:
        cfg = cfg.replace("protocol", budgets=[b for b in cfg.protocol.budgets if b > 0])
    return cfg


def clutter_class(world) -> tuple[int, float]:
    """(wall count, median wall length rounded to the cm) of a world."""
    walls = np.reshape(world.walls, (-1, 4))
    if len(walls) == 0:
        return 0, 0.0
    lengths = np.hypot(walls[:, 2] - walls[:, 0], walls[:, 3] - walls[:, 1])
    return len(walls), round(float(np.median(lengths)), 2)


def clutter_label(walls: int, length: float) -> str:
    return "no walls" if walls == 0 else f"{walls} x {length:.2f} m"


def world_class(world) -> tuple[tuple, str]:
    """(sort key, label) of a world's class: a structured suite's world by its kind and
    arena size (after every clutter class), any other by its clutter class (by wall
    length, then count: the open arena first)."""
    walls, length = clutter_class(world)
    match = STRUCTURED_NAME.match(world.name)
    if match is None:
        return (0, length, walls), clutter_label(walls, length)
    x0, x1, y0, y1 = world.arena
    return ((1, int(match["scale"]), match["kind"]),
            f"{match['kind']}, {x1 - x0:g} x {y1 - y0:g} m")


def generalization_rows(cfg: Config, out_dir: str | Path, rules: list[str]) -> list[dict]:
    """The table: one row per rule x budget x class stored under ``out_dir``, then one
    pooled over every class."""
    classes, clutter = {}, {}
    for path in cfg.protocol.worlds:
        world = load_world(world_file(path))
        classes[world.name] = world_class(world)
        clutter.setdefault(classes[world.name], clutter_class(world))
    rows = []
    for rule in rules:
        database = Path(out_dir) / rule / "results.sqlite"
        if not database.is_file():
            continue
        with ResultStore.read(database) as store:
            later = [r for r in store.episode_rows() if r["episode"] >= 2]
        for budget, group in sorted(group_rows(later, lambda r: r["budget"]).items()):
            by_class = group_rows(group, lambda r: classes.get(r["world"]))
            for key in sorted(k for k in by_class if k is not None):
                rows.append(_summary(rule, budget, key[1], clutter[key], by_class[key]))
            rows.append(_summary(rule, budget, ALL, (None, None),
                                 [r for r in group if r["world"] in classes]))
    return rows


def _summary(rule: str, budget: int, label: str, key, episodes: list[dict]) -> dict:
    q1, median, q3 = quartiles(r["extra_step_ratio"] for r in episodes)
    capped = sum(bool(r["capped"]) for r in episodes)
    return {"rule": rule, "budget": budget, "clutter": label, "walls": key[0],
            "wall_length": key[1], "worlds": len({r["world"] for r in episodes}),
            "episodes": len(episodes), "capped": capped,
            "capped_share": capped / len(episodes),
            "lost": sum(bool(r["capped"]) or r["extra_step_ratio"] > LOST for r in episodes),
            "contacts": sum(int(r["contacts"]) for r in episodes),
            "median": median, "q1": q1, "q3": q3}


def generalization_markdown(rows: list[dict], cap: int, per_optimum: float = 0.0) -> str:
    """The table of :func:`generalization_rows`; cap, per_optimum: protocol.max_actions
    and protocol.cap_per_optimum."""
    lines = ["Episodes 2-4 of every trial: median extra step ratio [Q1, Q3]; the capped "
             f"episodes (stopped at the cap of {cap_words(cap, per_optimum)} before the "
             f"goal) out of all; lost: those capped or above an extra step ratio of "
             f"{LOST:g}; the wall contacts. Per class: a structured suite's kind and arena "
             "size, or else the clutter class (wall count x wall length). RB = 0 is run "
             "once: the rules differ only after replay.", "",
             "| rule | RB | class | worlds | episodes | median [Q1, Q3] | capped | lost "
             "| contacts |", "|---" * 9 + "|"]
    for r in rows:
        label = f"**{r['clutter']}**" if r["clutter"] == ALL else r["clutter"]
        lines.append(f"| {r['rule']} | {format_budget(r['budget'])} | {label} | {r['worlds']} "
                     f"| {r['episodes']} | {r['median']:.2f} [{r['q1']:.2f}, {r['q3']:.2f}] "
                     f"| {r['capped']} ({100 * r['capped_share']:.1f} %) | {r['lost']} "
                     f"| {r['contacts']} |")
    return "\n".join(lines) + "\n"


def plot_generalization(rows: list[dict], fig=None, axes=None):
    """Two panels per class, for the replay budget(s) above 0: the median extra step
    ratio of episodes 2-4 with its interquartile range, and the capped share (%)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from pcnav.report.plots import label_log_ratio_axis

    if axes is None:
        fig = fig or Figure(figsize=(11.0, 4.6), layout="constrained")
        FigureCanvasAgg(fig)
        axes = fig.subplots(1, 2, sharex=True)
    replayed = [r for r in rows if r["budget"] > 0]
    labels = list(dict.fromkeys(r["clutter"] for r in replayed))
    labels.sort(key=lambda label: label == ALL)  # the pooled rows last, side by side
    series = list(dict.fromkeys((r["rule"], r["budget"]) for r in replayed))
    width = 0.8 / max(len(series), 1)
    for k, (rule, budget) in enumerate(series):
        line = {r["clutter"]: r for r in replayed if (r["rule"], r["budget"]) == (rule, budget)}
        x = np.array([labels.index(c) for c in line]) + (k - (len(series) - 1) / 2) * width
        # A log axis shows 0.2 and 20 alike; values below FLOOR are drawn at it.
        med = np.array([max(r["median"], FLOOR) for r in line.values()])
        err = np.array([[med[i] - max(r["q1"], FLOOR) for i, r in enumerate(line.values())],
                        [max(r["q3"], FLOOR) - med[i] for i, r in enumerate(line.values())]])
        name = f"{rule}, RB={format_budget(budget)}"
        axes[0].errorbar(x, med, yerr=err, fmt="o", color=f"C{k}", capsize=2, label=name)
        axes[1].bar(x, [100 * r["capped_share"] for r in line.values()], width=width,
                    color=f"C{k}", label=name)
    axes[0].set_yscale("log")
    label_log_ratio_axis(axes[0].yaxis)
    axes[1].set_ylim(0, max([1.0] + [100 * r["capped_share"] * 1.15 for r in replayed]))
    if replayed and not any(r["capped_share"] for r in replayed):  # say so, not an empty panel
        axes[1].text(0.5, 0.5, "no episode 2-4 capped", transform=axes[1].transAxes,
                     ha="center", va="center", color="0.35")
    axes[0].axhline(1.0, color="0.6", linewidth=0.8, linestyle="--")
    axes[0].set_ylabel("extra step ratio, episodes 2-4\n(median and IQR, log axis)")
    axes[1].set_ylabel("episodes 2-4 capped (%)")
    for ax in axes:
        ax.set_xticks(range(len(labels)), labels, rotation=45, ha="right")
        ax.set_xlabel("world class (kind and arena, or walls x wall length)"
                      if any("," in label for label in labels)
                      else "clutter class (walls x wall length)")
        ax.legend(fontsize=7)
    return fig, axes


def generalization_study(rules: list[str] | None = None) -> Study:
    """The study, as the study contract has it: one sweep per rule of ``rules`` (checked;
    default every rule of :data:`RULES`), RB = 0 under the first."""
    rules = rules_of(rules)
    return Study(
        "generalization", "rules", COLUMNS, variants_of=lambda cfg: list(rules),
        configure=lambda cfg, rule: rule_config(cfg, rule, rule == rules[0]),
        rows=lambda folder: generalization_rows(folder.cfg, folder.path, folder.variants),
        markdown=lambda rows, folder: generalization_markdown(
            rows, folder.cfg.protocol.max_actions, folder.cfg.protocol.cap_per_optimum),
        figure=lambda rows, folder: plot_generalization(rows)[0])


GENERALIZATION = generalization_study()
"""The study under every rule of :data:`RULES`."""
