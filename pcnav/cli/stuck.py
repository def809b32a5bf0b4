"""``pcnav stuck DIR --world W --budget B --trial N --episode E --out FILE.png``: why a
robot got stuck.

Reruns the stored trial (its own config, same seeds) up to the start of the capped
episode E, checks the rerun against the stored episodes, and draws the episode's
trajectory, the positions it oscillated between and the greedy actions of the place
cells around them (pcnav.studies.stuck). An episode that reached the goal is refused.
"""

from __future__ import annotations

import argparse

from pcnav.cli.options import add_figure_options, described, figure_output, integer, parse_budget


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "stuck", help="draw a capped episode of a stored trial and the greedy actions around "
        "where it got stuck", **described(__doc__))
    parser.add_argument("folder", metavar="DIR", help="results folder of 'pcnav run'")
    parser.add_argument("--world", required=True, metavar="NAME", help="world name, e.g. M104")
    parser.add_argument("--budget", required=True, metavar="B", help="replay budget, e.g. 16e6")
    parser.add_argument("--trial", required=True, help="trial index (0-based, as stored)")
    parser.add_argument("--episode", required=True, help="the capped episode (1-4)")
    parser.add_argument("--out", required=True, metavar="FILE",
                        help="figure to write: .png, .svg or .pdf (or see --format)")
    add_figure_options(parser)
    parser.set_defaults(func=stuck)


def stuck(args: argparse.Namespace) -> int:
    from pcnav.report.plots import save_figure
    from pcnav.studies.stuck import load_stuck_case, oscillation, stuck_figure

    out, fmt, dpi = figure_output(args)
    case = load_stuck_case(args.folder, args.world, parse_budget(args.budget),
                           integer("--trial", args.trial), integer("--episode", args.episode))
    fig, _ = stuck_figure(case)
    save_figure(fig, out, dpi=dpi, fmt=fmt)
    points, counts = oscillation(case.start.record["true_xy"])
    where = ", ".join(f"({x:.3f}, {y:.3f}) m x{c}"
                      for (x, y), c in zip(points[:2], counts[:2], strict=True))
    print(f"stuck: {out} ({case.start.record['actions']} actions; most visited in the last "
          f"400 steps: {where})")
    return 0
