"""``pcnav compare BASELINE REMEDY --budget B``: a paired comparison of two results
folders of the same trials (pcnav.studies.compare).

Per world and start (episodes 2-4, the budget's trials stored in both) and pooled: the
median extra step ratio and quartiles of each folder, their capped episodes, and the
difference and the ratio of the medians, each with a 95 % paired-bootstrap interval.
Two folders whose trials differ (another seed, world layout or start) are refused.
Prints the markdown table (the remedy table of docs/studies/stuck.md is ``pcnav compare
results/table1 results/table1_remedy --budget 16e6 --name "actor_bound = 10"``); ``--out``
also writes it to a file.
"""

from __future__ import annotations

import argparse

from pcnav.cli.options import described, integer, parse_budget
from pcnav.errors import PcnavError

MAX_RESAMPLES = 1_000_000
"""The most bootstrap resamples (each holds one draw of every pair in memory)."""


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "compare", help="paired comparison of two results folders of the same trials",
        **described(__doc__))
    parser.add_argument("baseline", metavar="BASELINE", help="results folder of 'pcnav run'")
    parser.add_argument("remedy", metavar="REMEDY", help="results folder of the same trials "
                        "under another config")
    parser.add_argument("--budget", required=True, metavar="B", help="replay budget, e.g. 16e6")
    parser.add_argument("--name", default="remedy", help="the remedy's column label")
    parser.add_argument("--out", metavar="FILE.md", help="also write the table to this file")
    parser.add_argument("--resamples", default="2000", help="bootstrap resamples (default 2000)")
    parser.add_argument("--seed", default="0", help="bootstrap seed (default 0)")
    parser.set_defaults(func=compare)


def compare(args: argparse.Namespace) -> int:
    from pathlib import Path

    from pcnav.studies.compare import compare_folders

    resamples = integer("--resamples", args.resamples)
    if not 1 <= resamples <= MAX_RESAMPLES:
        raise PcnavError(f"--resamples {resamples}: must be in 1..{MAX_RESAMPLES:,}")
    seed = integer("--seed", args.seed)
    if seed < 0:
        raise PcnavError(f"--seed {seed}: must be >= 0")
    if any(c in args.name for c in "|\r\n") or not args.name.strip():
        raise PcnavError(f"--name {args.name!r}: a column label of the table: not empty, "
                         "no '|' and no line break")
    if args.out is not None and not Path(args.out).resolve().parent.is_dir():
        raise PcnavError(f"--out {args.out}: no such folder {Path(args.out).resolve().parent}")
    print(compare_folders(args.baseline, args.remedy, parse_budget(args.budget), args.name,
                          seed=seed, resamples=resamples,
                          out=args.out), end="")
    return 0
