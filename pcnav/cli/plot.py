"""``pcnav plot trajectory DIR --trial N --out FILE``: draw a stored trial's episodes.

One panel per episode (small multiples): the walls, the goal, the episode's start, its
optimal path (dashed), the true path coloured by time (one colour bar) and, for a
dynamic robot, the odometry path the learner saw (dotted). ``--episode`` (repeatable)
chooses the episodes (default: all of the trial); ``--world`` and ``--budget`` are
needed only when the folder holds several. The format follows the extension of --out
(.png, .svg or .pdf) or --format; --dpi sets the resolution. Bad input prints one line
and exits 2, writing nothing.

Example: pcnav plot trajectory results/table1 --world M204 --budget 16e6 --trial 12
--episode 2 --episode 3 --out trial12.png
"""

from __future__ import annotations

import argparse

from pcnav.cli.options import (
    add_figure_options,
    described,
    figure_output,
    integer,
    parse_budget,
)
from pcnav.errors import PcnavError


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("plot", help="draw stored results (trajectories)",
                                   **described(__doc__))
    sub = parser.add_subparsers(dest="plot_command", required=True, metavar="FIGURE")
    traj = sub.add_parser("trajectory", help="a stored trial's episodes, one panel each",
                          **described(__doc__))
    traj.add_argument("folder", metavar="DIR", help="results folder of 'pcnav run'")
    traj.add_argument("--trial", required=True, help="trial index (0-based, as stored)")
    traj.add_argument("--out", required=True, metavar="FILE",
                      help="figure to write: .png, .svg or .pdf (or see --format)")
    traj.add_argument("--world", metavar="NAME", help="world name (if several are stored)")
    traj.add_argument("--budget", metavar="B", help="replay budget, e.g. 16e6 "
                      "(if several are stored)")
    traj.add_argument("--episode", action="append", metavar="E",
                      help="episode to draw, 1-based (repeatable; default: every episode)")
    add_figure_options(traj)
    traj.set_defaults(func=trajectory)


def trajectory(args: argparse.Namespace) -> int:
    from pcnav.experiment.results import open_stored_trial
    from pcnav.report.plots import save_figure
    from pcnav.report.trajectories import plot_episode_grid, trial_title

    out, fmt, dpi = figure_output(args)
    trial = integer("--trial", args.trial)
    budget = None if args.budget is None else parse_budget(args.budget)
    stored = open_stored_trial(args.folder, trial, world=args.world, budget=budget)
    episodes = stored.result.episodes
    wanted = [integer("--episode", e) for e in args.episode or []]
    numbers = [ep.episode for ep in episodes]
    for e in wanted:
        if e not in numbers:
            raise PcnavError(f"--episode {e}: the trial has episodes {numbers[0]}-{numbers[-1]}")
    chosen = [ep for ep in episodes if not wanted or ep.episode in wanted]
    result = stored.result
    try:
        optimal = stored.session.optimal_paths(stored.world_path)
        fig = plot_episode_grid(stored.world, [chosen], optimal,
                                title=trial_title(result.world, result.budget, result.trial))
    finally:
        stored.session.close()
    save_figure(fig, out, dpi=dpi, fmt=fmt)
    which = ", ".join(str(ep.episode) for ep in chosen)
    print(f"trajectory: {out} ({result.world} RB={args.budget or result.budget} trial "
          f"{trial}, episode{'s' if len(chosen) > 1 else ''} {which})")
    return 0
