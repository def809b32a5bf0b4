"""``pcnav noise-sweep CONFIG``: one dynamic sweep per odometry-noise level, then the
table and figure of extra step ratio and odometry error against the level
(pcnav.studies.noise_sweep).

One resumable sweep per level in ``OUT/noise_<percent>/`` (rerunning skips the stored
trials), then ``odometry_noise.csv``, ``odometry_noise.md`` and ``odometry_noise.png``
in OUT. ``--level`` (repeatable, a fraction: 0.05 = 5 %) replaces ``[robot]
noise_levels``; ``--tables-only`` runs nothing and tabulates what is stored.
"""

from __future__ import annotations

import argparse

from pcnav.cli.options import (
    add_variant_sweep_options,
    described,
    number,
    run_variant_sweep_command,
)


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "noise-sweep", help="learning against odometry noise (dynamic robot)",
        **described(__doc__))
    parser.add_argument("config", help="noise-sweep config (TOML), e.g. "
                        "experiments/odometry_noise.toml")
    parser.add_argument("--level", action="append", metavar="P",
                        help="noise level as a fraction, e.g. 0.05 (repeatable; replaces "
                             "[robot] noise_levels)")
    add_variant_sweep_options(parser, "level")
    parser.set_defaults(func=noise_sweep)


def noise_sweep(args: argparse.Namespace) -> int:
    from pcnav.studies.noise_sweep import levels_of, run_noise_sweep, write_noise_sweep

    levels = ([("robot", "noise_levels", [number("--level", level) for level in args.level],
                " ".join(f"--level {level}" for level in args.level))] if args.level else [])
    return run_variant_sweep_command(
        args, levels, run=run_noise_sweep, write=write_noise_sweep,
        variants_of=lambda cfg: levels_of(cfg, args.config), what="odometry noise")
