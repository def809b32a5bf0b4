"""The odometry-noise sweep: what wheel slip and encoder noise do to learning.

A noise-sweep config is an ordinary experiment config (dynamic motion) whose
``[robot] noise_levels`` lists the levels to run. Level p sets both ``wheel_slip`` and
``encoder_noise`` to p (relative standard deviations, 0.05 = 5 %). Each level is one
ordinary, resumable sweep (``pcnav.experiment.run_sweep``) into ``OUT/noise_<p in %>/``,
so every stored result keeps the identity checks of ``pcnav run``; levels share their
trial seeds (the learner's stream does not depend on the noise). Then, from whatever
is stored in those folders:

- ``odometry_noise.csv`` / ``odometry_noise.md``: per level, world and budget, the
  median extra step ratio of episodes 2-4 with its quartiles, how many of those
  episodes were capped or touched a wall, and the final odometry error (distance
  between the true and the odometry position at an episode's end, m) of episodes 2-4
  (median, quartiles) and of episode 1 (median);
- ``odometry_noise.png``: both medians (with their interquartile bands) against the
  noise level, one line per world and budget.

    pcnav noise-sweep experiments/odometry_noise.toml [--out DIR] [--workers N]
        [--trials N] [--level P]... [--set section.key=value]... [--tables-only]
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pcnav.config import Config
from pcnav.errors import ConfigError, PcnavError
from pcnav.experiment.store import ResultStore
from pcnav.experiment.sweep import run_variants
from pcnav.report.tables import format_budget, group_rows, quartiles, write_rows

COLUMNS = ("level", "world", "budget", "episodes", "capped", "with_contacts",
           "ratio_median", "ratio_q1", "ratio_q3", "error_median", "error_q1", "error_q3",
           "episode1_error_median")


def level_name(level: float) -> str:
    """0.05 -> 'noise_5' (the level in percent): the level's results folder."""
    return f"noise_{level * 100:g}"


def levels_of(cfg: Config, source: str = "<config>") -> list[float]:
    levels = list(cfg.robot.noise_levels)
    if not levels:
        raise ConfigError(f"{source}: robot.noise_levels: must list at least one level")
    return levels


def level_config(cfg: Config, level: float) -> Config:
    """The ordinary config of one level: slip and encoder noise set, no level list."""
    return cfg.replace("robot", wheel_slip=level, encoder_noise=level, noise_levels=[])


def run_noise_sweep(cfg: Config, out_dir: str | Path, *, source: str = "<config>",
                    workers: int | None = None, progress: bool = True) -> list[Path]:
    """Run (or resume) every level's sweep, then write the table and the figure."""
    levels = levels_of(cfg, source)
    run_variants({level_name(level): level_config(cfg, level) for level in levels}, out_dir,
                 source=source, workers=workers, progress=progress)
    return write_noise_sweep(out_dir, levels)


def final_odometry_error(true_xy: np.ndarray, odometry_xy: np.ndarray) -> float:
    """Distance between the true and the odometry position at the episode's end (m)."""
    return float(np.hypot(*(true_xy[-1] - odometry_xy[-1])))


def noise_rows(out_dir: str | Path, levels: list[float]) -> list[dict]:
    """The table: one row per level x world x budget stored under ``out_dir``."""
    rows = []
    for level in levels:
        database = Path(out_dir) / level_name(level) / "results.sqlite"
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
            rows.append({"level": level, "world": world, "budget": budget,
                         "episodes": len(later), "capped": sum(e.capped for e in later),
                         "with_contacts": sum(e.contacts > 0 for e in later),
                         "ratio_median": r2, "ratio_q1": r1, "ratio_q3": r3,
                         "error_median": e2, "error_q1": e1, "error_q3": e3,
                         "episode1_error_median": float(np.median(first))})
    return sorted(rows, key=lambda r: (r["world"], r["budget"], r["level"]))


def noise_markdown(rows: list[dict]) -> str:
    lines = ["Episodes 2-4: extra step ratio and final odometry error (m), median [Q1, Q3]; "
             "capped and wall-touching episodes out of all; episode 1's median final error.", "",
             "| world | RB | noise | extra step ratio | final odometry error (m) | capped "
             "| touched a wall | episode 1 error (m) |", "|---" * 8 + "|"]
    for r in rows:
        lines.append(
            f"| {r['world']} | {format_budget(r['budget'])} | {r['level'] * 100:g} % "
            f"| {r['ratio_median']:.2f} [{r['ratio_q1']:.2f}, {r['ratio_q3']:.2f}] "
            f"| {r['error_median']:.3f} [{r['error_q1']:.3f}, {r['error_q3']:.3f}] "
            f"| {r['capped']}/{r['episodes']} | {r['with_contacts']}/{r['episodes']} "
            f"| {r['episode1_error_median']:.3f} |")
    return "\n".join(lines) + "\n"


def plot_noise_sweep(rows: list[dict], fig=None, axes=None):
    """Two panels against the noise level (%): the median extra step ratio of episodes
    2-4 and their median final odometry error, each with its interquartile band."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    if axes is None:
        fig = fig or Figure(figsize=(10.0, 4.2), layout="constrained")
        FigureCanvasAgg(fig)
        axes = fig.subplots(1, 2)
    panels = (("ratio", "extra step ratio, episodes 2-4"),
              ("error", "final odometry error, episodes 2-4 (m)"))
    for ax, (key, label) in zip(axes, panels, strict=True):
        for k, group in enumerate(dict.fromkeys((r["world"], r["budget"]) for r in rows)):
            line = [r for r in rows if (r["world"], r["budget"]) == group]
            x = np.array([r["level"] * 100 for r in line])
            ax.plot(x, [r[f"{key}_median"] for r in line], "o-", color=f"C{k}",
                    label=f"{group[0]}, RB={format_budget(group[1])}")
            ax.fill_between(x, [r[f"{key}_q1"] for r in line], [r[f"{key}_q3"] for r in line],
                            color=f"C{k}", alpha=0.15, linewidth=0)
        ax.set_xlabel("odometry noise: wheel slip = encoder noise (% std)")
        ax.set_ylabel(f"{label} (median, IQR)")
        ax.set_xticks(sorted({r["level"] * 100 for r in rows}))
        ax.legend(fontsize=7)
    return fig, axes


def write_noise_sweep(out_dir: str | Path, levels: list[float]) -> list[Path]:
    """odometry_noise.csv, odometry_noise.md and odometry_noise.png in ``out_dir``."""
    from pcnav.report.plots import save_figure

    out_dir = Path(out_dir)
    rows = noise_rows(out_dir, levels)
    if not rows:
        raise PcnavError(f"{out_dir}: no stored results of noise levels "
                         f"{', '.join(f'{v:g}' for v in levels)}")
    table_csv, table_md, png = (out_dir / f"odometry_noise.{ext}" for ext in ("csv", "md", "png"))
    write_rows(rows, COLUMNS, table_csv, table_md, noise_markdown(rows))
    fig, _ = plot_noise_sweep(rows)
    save_figure(fig, png)
    return [table_csv, table_md, png]
