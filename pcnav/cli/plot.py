"""``pcnav plot trajectory DIR --trial N --out FILE``: draw a stored trial's episodes;
``pcnav plot run DIR``: redraw a run's figures from its folder.

One panel per episode (small multiples): the walls, the goal, the episode's start, its
optimal path (dashed), the true path coloured by time (one colour bar) and, for a
dynamic robot, the odometry path the learner saw (dotted). ``--episode`` (repeatable)
chooses the episodes (default: all of the trial); ``--world`` and ``--budget`` are
needed only when the folder holds several. The format follows the extension of --out
(.png, .svg or .pdf) or --format; --dpi sets the resolution. Bad input prints one line
and exits 2, writing nothing.

Example: pcnav plot trajectory results/table1 --world M204 --budget 16e6 --trial 12
--episode 2 --episode 3 --out trial12.png

``pcnav plot run DIR [--out FOLDER] [--format png|svg|pdf] [--dpi N]`` redraws the
figures 'pcnav run' wrote into DIR/figures (Figs. 5-7 and the path matrix and value map
of every world) from the stored trials and DIR/config.toml, into FOLDER (default
DIR/figures), e.g. as PDF for a paper: pcnav plot run results/table1 --format pdf
"""

from __future__ import annotations

import argparse

from pcnav.cli.options import (
    FIGURE_FORMATS,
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
    run = sub.add_parser("run", help="redraw a run's figures from its folder",
                         **described(__doc__))
    run.add_argument("folder", metavar="DIR", help="results folder of 'pcnav run'")
    run.add_argument("--out", metavar="FOLDER", help="folder for the figures (default: "
                     "DIR/figures): a new or empty folder, or one of pcnav's")
    run.add_argument("--format", choices=FIGURE_FORMATS, default="png", help="figure format "
                     "(default png)")
    run.add_argument("--dpi", metavar="N", default="110",
                     help="resolution in dots per inch, 30-1200 (default 110)")
    run.set_defaults(func=redraw_run)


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


def redraw_run(args: argparse.Namespace) -> int:
    from contextlib import nullcontext
    from pathlib import Path

    from pcnav.config import load_config
    from pcnav.experiment.folder import is_pcnav_folder, output_folder
    from pcnav.experiment.results import open_results
    from pcnav.experiment.store import ResultStore
    from pcnav.experiment.sweep import plan, validate
    from pcnav.report.figures import write_figures

    folder = Path(args.folder)
    dpi = integer("--dpi", args.dpi)
    if not 30 <= dpi <= 1200:
        raise PcnavError(f"--dpi {dpi}: must be 30-1200")
    open_results(folder).close()  # a results folder, or one line saying why not
    with ResultStore.read(folder / "results.sqlite") as store:
        config = folder / "config.toml"
        if not config.is_file():
            raise PcnavError(f"{folder}: no config.toml (written by 'pcnav run')")
        cfg = load_config(config)
        session = validate(cfg, str(config))
        try:
            stored = store.stored_keys()
            specs = [s for s in plan(session.cfg, session) if s.key in stored]
            if not specs:
                raise PcnavError(f"{folder}: holds no trial of its config.toml")
            out = Path(args.out) if args.out else folder / "figures"
            # The run's own figures/ is pcnav's, as its folder is; any other is checked.
            own = out.resolve() == (folder / "figures").resolve() and is_pcnav_folder(folder)
            with nullcontext(out) if own else output_folder(out):
                written = write_figures(store, session, specs, out, fmt=args.format, dpi=dpi)
        finally:
            session.close()
    print(f"figures: {out} ({len(written)} {args.format.upper()})")
    return 0
