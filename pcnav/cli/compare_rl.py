"""``pcnav compare-rl CONFIG``: pcnav's learner against MaskablePPO on the same mazes,
robot, starts and scoring (pcnav.studies.compare_rl; needs the rl extra).

pcnav's sweep in ``OUT/pcnav/`` (resumable), then the study's units (pcnav's reruns for
their CPU time, PPO's runs: one per maze, protocol, start and seed) on the same workers,
each stored whole in ``OUT/units.sqlite`` as it ends (rerunning skips the stored ones),
then ``compare_rl.csv``, ``compare_rl.md`` and ``compare_rl.png`` in OUT. ``--seeds`` and
``--steps`` set rl.seeds and rl.steps; ``--trials`` protocol.trials; ``--world``
(repeatable) replaces protocol.worlds; ``--tables-only`` runs nothing and tabulates what
is stored.
"""

from __future__ import annotations

import argparse

from pcnav.cli.options import add_study_options, described, integer, run_study_command
from pcnav.studies.compare_rl_units import RLConfig  # noqa: F401  (registers the [rl] section)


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
    from pcnav.studies.compare_rl import COMPARE_RL

    flags = [("rl", key, integer(f"--{key}", value), f"--{key} {value}")
             for key, value in (("seeds", args.seeds), ("steps", args.steps))
             if value is not None]
    if args.world:
        flags.append(("protocol", "worlds", [str(world_file(w).resolve()) for w in args.world],
                      " ".join(f"--world {w}" for w in args.world)))
    return run_study_command(args, COMPARE_RL, flags, what="compare-rl")
