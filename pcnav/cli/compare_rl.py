"""``pcnav compare-rl CONFIG``: pcnav's learner against MaskablePPO on the same mazes,
robot, starts and scoring (pcnav.studies.compare_rl; needs the rl extra).

pcnav's sweep in ``OUT/pcnav/`` (resumable), PPO's units in ``OUT/units/`` (one file per
maze, protocol, start and seed; rerunning skips the stored ones), then
``compare_rl.csv``, ``compare_rl.md`` and ``compare_rl.png`` in OUT. ``--seeds`` and
``--steps`` set rl.seeds and rl.steps; ``--trials`` protocol.trials; ``--world``
(repeatable) replaces protocol.worlds; ``--tables-only`` runs nothing and tabulates what
is stored.
"""

from __future__ import annotations

import argparse

from pcnav.cli.options import (
    add_study_options,
    described,
    integer,
    parse_workers,
    results_folder,
)
from pcnav.studies.compare_rl_units import load_study  # (registers the [rl] section)


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "compare-rl", help="pcnav's replay learner against MaskablePPO (sample efficiency)",
        **described(__doc__))
    parser.add_argument("config", help="compare-rl config (TOML), e.g. "
                        "experiments/compare_rl.toml")
    parser.add_argument("--world", action="append", metavar="PATH",
                        help="world file or bundled name, e.g. M104 (repeatable; replaces "
                             "protocol.worlds)")
    parser.add_argument("--seeds", metavar="N", help="PPO seeds per protocol (rl.seeds)")
    parser.add_argument("--steps", metavar="S", help="protocol (b)'s env-step cap (rl.steps)")
    parser.add_argument("--trials", metavar="T", help="pcnav's trials per maze "
                        "(protocol.trials)")
    parser.add_argument("--workers", metavar="W", default="1",
                        help="worker processes (default 1)")
    add_study_options(parser)
    parser.set_defaults(func=compare_rl)


def compare_rl(args: argparse.Namespace) -> int:
    from pcnav.config import world_file
    from pcnav.studies.compare_rl import run_compare_rl

    overrides = list(args.overrides)
    if args.trials is not None:
        overrides.append(("protocol", "trials", integer("--trials", args.trials),
                          f"--trials {args.trials}"))
    if args.world:
        overrides.append(("protocol", "worlds", [str(world_file(w).resolve()) for w in args.world],
                          " ".join(f"--world {w}" for w in args.world)))
    rl = {key: integer(f"--{key}", value) for key, value in
          (("seeds", args.seeds), ("steps", args.steps)) if value is not None}
    cfg, rl_cfg = load_study(args.config, overrides, rl)
    workers = parse_workers(args.workers)
    out = results_folder(args.out, args.config)
    if args.tables_only:
        from pcnav.studies.compare_rl_report import write_compare_rl

        paths = write_compare_rl(out, cfg, rl_cfg)
    else:
        paths = run_compare_rl(cfg, rl_cfg, out, source=args.config, workers=workers,
                               progress=not args.no_progress)
    print("compare-rl: " + ", ".join(map(str, paths)))
    return 0
