"""``pcnav budget-curve CONFIG``: every replay strategy's sweep over the budgets, then
the table and figure of episodes 2-4 against the budget (pcnav.studies.budget_curve).

One resumable sweep per strategy in ``OUT/<strategy>/`` (rerunning skips the stored
trials), then ``budget_curve.csv``, ``budget_curve.md`` and ``budget_curve.png`` in
OUT. ``--strategy`` (repeatable) replaces ``[replay] strategies``; ``--trials`` sets
protocol.trials; ``--tables-only`` runs nothing and tabulates what is stored.
"""

from __future__ import annotations

import argparse
import typing

from pcnav.cli.options import add_variant_sweep_options, described, run_study_command
from pcnav.config import ReplayStrategy


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "budget-curve", help="compare the replay strategies over the replay budgets",
        **described(__doc__))
    parser.add_argument("config", help="budget-curve config (TOML), e.g. "
                        "experiments/budget_curve.toml")
    parser.add_argument("--strategy", action="append",
                        metavar="{" + ",".join(typing.get_args(ReplayStrategy)) + "}",
                        help="replay strategy (repeatable; replaces [replay] strategies)")
    add_variant_sweep_options(parser, "strategy")
    parser.set_defaults(func=budget_curve)


def budget_curve(args: argparse.Namespace) -> int:
    from pcnav.studies.budget_curve import BUDGET_CURVE

    strategies = [("replay", "strategies", args.strategy)] if args.strategy else []
    return run_study_command(args, BUDGET_CURVE, strategies, what="budget curve")
