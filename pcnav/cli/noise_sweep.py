"""``pcnav noise-sweep CONFIG``: one dynamic sweep per odometry-noise level and
localizer, then the table and figure of extra step ratio and pose error against the
level (pcnav.studies.noise_sweep).

One resumable sweep per level and localizer in ``OUT/noise_<percent>[_<localizer>]/``
(rerunning skips the stored trials), then ``odometry_noise.csv``, ``odometry_noise.md``
and ``odometry_noise.png`` in OUT. ``--level`` (repeatable, a fraction: 0.05 = 5 %)
replaces ``[robot] noise_levels``, ``--localization`` (repeatable) ``[robot]
localizations``; ``--tables-only`` runs nothing and tabulates what is stored.
"""

from __future__ import annotations

import argparse

from pcnav.cli.options import add_variant_sweep_options, described, number, run_study_command


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "noise-sweep", help="learning against odometry noise (dynamic robot)",
        **described(__doc__))
    parser.add_argument("config", help="noise-sweep config (TOML), e.g. "
                        "experiments/odometry_noise.toml")
    parser.add_argument("--level", action="append", metavar="P",
                        help="noise level as a fraction, e.g. 0.05 (repeatable; replaces "
                             "[robot] noise_levels)")
    parser.add_argument("--localization", action="append", metavar="NAME",
                        choices=("odometry", "scan_match", "true_pose"),
                        help="localizer to compare at every level: odometry, scan_match or "
                             "true_pose (repeatable; replaces [robot] localizations)")
    add_variant_sweep_options(parser, "level")
    parser.set_defaults(func=noise_sweep)


def noise_sweep(args: argparse.Namespace) -> int:
    from pcnav.studies.noise_sweep import NOISE_SWEEP

    flags = ([("robot", "noise_levels", [number("--level", level) for level in args.level],
               " ".join(f"--level {level}" for level in args.level))] if args.level else [])
    if args.localization:
        flags.append(("robot", "localizations", args.localization,
                      " ".join(f"--localization {name}" for name in args.localization)))
    return run_study_command(args, NOISE_SWEEP, flags, what="odometry noise")
