"""``pcnav budget-curve CONFIG``: every replay strategy's sweep over the budgets, then
the table and figure of episodes 2-4 against the budget (pcnav.budget_curve).

One resumable sweep per strategy in ``OUT/<strategy>/`` (rerunning skips the stored
trials), then ``budget_curve.csv``, ``budget_curve.md`` and ``budget_curve.png`` in
OUT. ``--strategy`` (repeatable) replaces ``[replay] strategies``; ``--trials`` sets
protocol.trials; ``--tables-only`` runs nothing and tabulates what is stored.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from pcnav.commands.run import add_variant_sweep_options, parse_workers


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "budget-curve", help="compare the replay strategies over the replay budgets",
        description=__doc__.splitlines()[0])
    parser.add_argument("config", help="budget-curve config (TOML), e.g. "
                        "experiments/budget_curve.toml")
    parser.add_argument("--strategy", action="append", metavar="S",
                        help="replay strategy (repeatable; replaces [replay] strategies)")
    add_variant_sweep_options(parser, "strategy")
    parser.set_defaults(func=budget_curve)


def budget_curve(args: argparse.Namespace) -> int:
    from pcnav.budget_curve import run_budget_curve, strategies_of, write_budget_curve
    from pcnav.config import load_config

    overrides = list(args.overrides)
    if args.trials is not None:
        overrides.append(f"protocol.trials={args.trials}")
    if args.strategy:
        overrides.append(f"replay.strategies={json.dumps(args.strategy)}")
    cfg = load_config(args.config, overrides)
    workers = parse_workers(args.workers)
    out = Path(args.out) if args.out else Path("results") / Path(args.config).stem
    if args.tables_only:
        paths = write_budget_curve(out, strategies_of(cfg))
    else:
        paths = run_budget_curve(cfg, out, source=args.config, workers=workers,
                                 progress=not args.no_progress)
    print("budget curve: " + ", ".join(map(str, paths)))
    return 0
