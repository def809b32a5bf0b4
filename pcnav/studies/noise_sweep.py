"""The odometry-noise sweep: what wheel slip and encoder noise do to learning, and
what localization wins back.

A noise-sweep config is an ordinary experiment config (dynamic motion) whose
``[robot] noise_levels`` lists the levels to run. Level p sets both ``wheel_slip`` and
``encoder_noise`` to p (relative standard deviations, 0.05 = 5 %). ``[robot]
localizations`` (default: ``localization`` alone) lists the localizers compared at
every level: 'odometry', 'scan_match', and 'true_pose' (the perfect once-per-action
fix, the ceiling). Each level and localizer is one ordinary, resumable sweep
(``pcnav.experiment.run_sweep``) into ``OUT/noise_<p in %>/`` ('odometry') or
``OUT/noise_<p in %>_<localization>/``, so every stored result keeps the identity
checks of ``pcnav run``; all share their trial seeds (the learner's stream depends on
neither the noise nor the scanner). Then, from whatever is stored in those folders:

- ``odometry_noise.csv`` / ``odometry_noise.md``: per level, localizer, world and
  budget, the median extra step ratio of episodes 2-4 with its quartiles, how many of
  those episodes were capped or touched a wall, and the final pose error (distance
  between the true and the believed position at an episode's end, m) of episodes 2-4
  (median, quartiles) and of episode 1 (median);
- ``odometry_noise.png``: both medians (with their interquartile bands) against the
  noise level, one line per localizer, world and budget.

The study keeps the study contract (:data:`NOISE_SWEEP`, pcnav.studies.contract: run
with ``run_study``, tabulated with ``write_study``); its variants are the levels x
localizers, and its figure is drawn whole (``figure``: two panels against the level).

    pcnav noise-sweep experiments/odometry_noise.toml [--out DIR] [--workers N]
        [--trials N] [--level P]... [--set section.key=value]... [--tables-only]
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pcnav.config import Config, load_config
from pcnav.errors import ConfigError
from pcnav.experiment.store import ResultStore
from pcnav.report.tables import format_budget, group_rows, quartiles
from pcnav.studies.contract import Study

COLUMNS = ("level", "localization", "world", "budget", "episodes", "capped", "with_contacts",
           "ratio_median", "ratio_q1", "ratio_q3", "error_median", "error_q1", "error_q3",
           "episode1_error_median")


def level_name(level: float, localization: str = "odometry") -> str:
    """0.05 -> 'noise_5' (the level in percent), 'noise_5_scan_match' with a localizer:
    the results folder of a level and localizer."""
    name = f"noise_{level * 100:g}"
    return name if localization == "odometry" else f"{name}_{localization}"


def levels_of(cfg: Config, source: str = "<config>") -> list[float]:
    levels = list(cfg.robot.noise_levels)
    if not levels:
        raise ConfigError(f"{source}: robot.noise_levels: must list at least one level")
    if len(set(levels)) != len(levels):
        raise ConfigError(f"{source}: robot.noise_levels: repeated level in "
                          f"{', '.join(f'{v:g}' for v in levels)}")
    return levels


def localizations_of(cfg: Config, source: str = "<config>") -> list[str]:
    """The localizers compared: [robot] localizations, or localization alone."""
    names = list(cfg.robot.localizations) or [cfg.robot.localization]
    if len(set(names)) != len(names):
        raise ConfigError(f"{source}: robot.localizations: repeated localization in "
                          f"{', '.join(names)}")
    return names


def level_config(cfg: Config, level: float, localization: str | None = None) -> Config:
    """The ordinary config of one level (and localizer): slip and encoder noise set, no
    lists."""
    return cfg.replace("robot", wheel_slip=level, encoder_noise=level, noise_levels=[],
                       localizations=[], localization=localization or cfg.robot.localization)


def load_noise_sweep(path: str | Path, overrides: list) -> tuple[Config, None]:
    """The sweep's config, its levels and localizers checked (errors name ``path``)."""
    cfg = load_config(path, overrides)
    levels_of(cfg, str(path))
    localizations_of(cfg, str(path))
    return cfg, None


def sweeps_of(cfg: Config) -> dict[str, tuple[float, str]]:
    """Each sweep's folder name -> its level and localizer, level by level."""
    return {level_name(level, loc): (level, loc)
            for level in levels_of(cfg) for loc in localizations_of(cfg)}


def final_odometry_error(true_xy: np.ndarray, odometry_xy: np.ndarray) -> float:
    """Distance between the true and the believed position at the episode's end (m)."""
    return float(np.hypot(*(true_xy[-1] - odometry_xy[-1])))


def noise_rows(out_dir: str | Path, levels: list[float],
               localizations: list[str] = ("odometry",)) -> list[dict]:
    """The table: one row per level x localizer x world x budget stored under
    ``out_dir``."""
    rows = []
    for level, localization in ((v, loc) for v in levels for loc in localizations):
        database = Path(out_dir) / level_name(level, localization) / "results.sqlite"
        if not database.is_file():
            continue
        with ResultStore.read(database) as store:
            episodes = [e for world, budget, trial in sorted(store.stored_keys())
                        for e in store.load_trial(world, budget, trial).episodes]
        for (world, budget), group in group_rows(episodes, lambda e: (e.world, e.budget)).items():
            later = [e for e in group if e.episode >= 2]
            first = [final_odometry_error(e.true_xy, e.odometry_xy)
                     for e in group if e.episode == 1]
            r1, r2, r3 = quartiles(e.extra_step_ratio for e in later)
            e1, e2, e3 = quartiles(final_odometry_error(e.true_xy, e.odometry_xy) for e in later)
            rows.append({"level": level, "localization": localization, "world": world,
                         "budget": budget,
                         "episodes": len(later), "capped": sum(e.capped for e in later),
                         "with_contacts": sum(e.contacts > 0 for e in later),
                         "ratio_median": r2, "ratio_q1": r1, "ratio_q3": r3,
                         "error_median": e2, "error_q1": e1, "error_q3": e3,
                         "episode1_error_median": float(np.median(first))})
    order = {name: k for k, name in enumerate(localizations)}
    return sorted(rows, key=lambda r: (r["world"], r["budget"], order[r["localization"]],
                                       r["level"]))


def noise_markdown(rows: list[dict]) -> str:
    lines = ["Episodes 2-4: extra step ratio and final pose error (m: believed against true "
             "position), median [Q1, Q3]; capped and wall-touching episodes out of all; "
             "episode 1's median final error.", "",
             "| world | RB | localization | noise | extra step ratio | final pose error (m) "
             "| capped | touched a wall | episode 1 error (m) |", "|---" * 9 + "|"]
    for r in rows:
        lines.append(
            f"| {r['world']} | {format_budget(r['budget'])} | {r['localization']} "
            f"| {r['level'] * 100:g} % "
            f"| {r['ratio_median']:.2f} [{r['ratio_q1']:.2f}, {r['ratio_q3']:.2f}] "
            f"| {r['error_median']:.3f} [{r['error_q1']:.3f}, {r['error_q3']:.3f}] "
            f"| {r['capped']}/{r['episodes']} | {r['with_contacts']}/{r['episodes']} "
            f"| {r['episode1_error_median']:.3f} |")
    return "\n".join(lines) + "\n"


LOCALIZER_COLOURS = {"odometry": "tab:red", "scan_match": "tab:blue", "true_pose": "tab:green"}
"""Each localizer's colour in the sweep's figure; worlds and budgets differ by line style."""
LINE_STYLES = ("-", "--", ":", "-.")
SYMLOG_FLOOR = {"ratio": 0.1, "error": 0.001}
"""Below this the panels' axes are linear (extra step ratio, pose error in m): the
medians span three decades and the ceiling's error is 0."""


def plot_noise_sweep(rows: list[dict], fig=None, axes=None):
    """Two panels against the noise level (%): the median extra step ratio of episodes
    2-4 and their median final pose error, each with its interquartile band, on
    symmetric-log axes; one colour per localizer, one line style per world and budget."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    if axes is None:
        fig = fig or Figure(figsize=(10.0, 4.6), layout="constrained")
        FigureCanvasAgg(fig)
        axes = fig.subplots(1, 2)
    panels = (("ratio", "extra step ratio, episodes 2-4"),
              ("error", "final pose error, episodes 2-4 (m)"))
    groups = list(dict.fromkeys((r["localization"], r["world"], r["budget"]) for r in rows))
    styles = {wb: LINE_STYLES[k % len(LINE_STYLES)]
              for k, wb in enumerate(dict.fromkeys((r["world"], r["budget"]) for r in rows))}
    for ax, (key, label) in zip(axes, panels, strict=True):
        for k, group in enumerate(groups):
            line = [r for r in rows if (r["localization"], r["world"], r["budget"]) == group]
            x = np.array([r["level"] * 100 for r in line])
            colour = LOCALIZER_COLOURS.get(group[0], f"C{k}")
            ax.plot(x, [r[f"{key}_median"] for r in line], marker="o",
                    linestyle=styles[group[1:]], color=colour,
                    label=f"{group[0]}: {group[1]}, RB={format_budget(group[2])}")
            ax.fill_between(x, [r[f"{key}_q1"] for r in line], [r[f"{key}_q3"] for r in line],
                            color=colour, alpha=0.1, linewidth=0)
        ax.set_yscale("symlog", linthresh=SYMLOG_FLOOR[key])
        ax.set_ylim(bottom=0.0)
        ax.set_xlabel("odometry noise: wheel slip = encoder noise (% std)")
        ax.set_ylabel(f"{label} (median, IQR)")
        ax.set_xticks(sorted({r["level"] * 100 for r in rows}))
        ax.grid(True, which="major", alpha=0.3)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=min(3, len(labels)),
               fontsize=8, frameon=False)
    return fig, axes


NOISE_SWEEP = Study(
    "odometry_noise", "sweeps", COLUMNS,
    variants_of=lambda cfg: list(sweeps_of(cfg)),
    configure=lambda cfg, sweep: level_config(cfg, *sweeps_of(cfg)[sweep]),
    rows=lambda folder: noise_rows(folder.path, levels_of(folder.cfg),
                                   localizations_of(folder.cfg)),
    markdown=lambda rows, folder: noise_markdown(rows),
    figure=lambda rows, folder: plot_noise_sweep(rows)[0], load=load_noise_sweep)
"""The noise sweep, as the study contract has it: one sweep per level and localizer."""
