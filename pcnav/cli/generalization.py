"""``pcnav generalization CONFIG``: the learner on a world suite under each replay rule,
then the table and figure per world class: a structured suite's kind and arena size, or
else the clutter class (pcnav.studies.generalization).

One resumable sweep per rule in ``OUT/<rule>/`` (rerunning skips the stored trials),
then ``generalization.csv``, ``generalization.md`` and ``generalization.png`` in OUT.
``--rule`` (repeatable) picks rules (default: all; RB = 0 runs under the first);
``--trials`` sets protocol.trials;
``--tables-only`` runs nothing and tabulates what is stored.
"""

from __future__ import annotations

import argparse

from pcnav.cli.options import add_variant_sweep_options, described, run_study_command


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "generalization", help="run a world suite under each replay rule, per world class",
        **described(__doc__))
    parser.add_argument("config", help="generalization config (TOML), e.g. "
                        "experiments/generalization.toml")
    parser.add_argument("--rule", action="append", metavar="R",
                        help="replay rule: paper, actor-bound, familiarity, or config (the "
                             "config's own settings; repeatable; default: the first three)")
    add_variant_sweep_options(parser, "rule")
    parser.set_defaults(func=generalization)


def generalization(args: argparse.Namespace) -> int:
    from pcnav.studies.generalization import generalization_study

    return run_study_command(args, generalization_study(args.rule), what="generalization")
