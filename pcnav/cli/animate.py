"""``pcnav animate DIR --trial N --out FILE.gif``: a GIF of one trial's four episodes.

Reads ``DIR/results.sqlite`` (written by ``pcnav run``): the robot, its trail, the
walls, the goal and, faint in the background, the greedy action field (see
:mod:`pcnav.report.animation` for which snapshot each episode shows). ``--world`` and
``--budget`` choose among several stored worlds/budgets (needed only when there
are several). One frame per action; an episode longer than ``--frames-per-episode``
frames is subsampled evenly (first and last positions kept).
"""

from __future__ import annotations

import argparse

from pcnav.cli.options import described, integer, number, parse_budget


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("animate", help="animate a stored trial's episodes as a GIF",
                                   **described(__doc__))
    parser.add_argument("folder", metavar="DIR", help="results folder of 'pcnav run'")
    parser.add_argument("--trial", required=True, help="trial index (0-based, as stored)")
    parser.add_argument("--out", required=True, metavar="FILE.gif", help="GIF file to write")
    parser.add_argument("--world", metavar="NAME", help="world name (if several are stored)")
    parser.add_argument("--budget", metavar="B", help="replay budget, e.g. 16e6 "
                        "(if several are stored)")
    parser.add_argument("--fps", default="10", help="frames per second (default 10)")
    parser.add_argument("--frames-per-episode", default="100", metavar="N",
                        help="frame cap per episode; longer episodes are subsampled "
                             "evenly (default 100)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.set_defaults(func=animate)


def animate(args: argparse.Namespace) -> int:
    from pcnav.experiment.results import open_stored_trial
    from pcnav.report.animation import TrialAnimation, animate_trial

    trial = integer("--trial", args.trial)
    fps = number("--fps", args.fps)
    cap = integer("--frames-per-episode", args.frames_per_episode)
    budget = None if args.budget is None else parse_budget(args.budget)
    stored = open_stored_trial(args.folder, trial, world=args.world, budget=budget)
    frames = animate_trial(TrialAnimation.of(stored), args.out, fps=fps,
                           frames_per_episode=cap, progress=not args.no_progress)
    print(f"animation: {args.out} ({frames} frames, {frames / fps:.1f} s)")
    return 0
