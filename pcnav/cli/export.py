"""``pcnav export DIR --out OUT``: every stored trajectory as one tidy CSV.

Writes OUT/trajectories.csv, one row per position of every episode in DIR (a results
folder of 'pcnav run'): world, budget, trial, episode, step, x_true, y_true, x_odom,
y_odom (metres; step 0 is the start, so an episode of A actions has A + 1 rows; the
odometry equals the true position for a kinematic robot). It reads as is with
pandas.read_csv; the episodes themselves are DIR/episodes.csv. From Python:
pcnav.open_results(DIR).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from pcnav.cli.options import described


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("export", help="write every stored trajectory as a CSV",
                                   **described(__doc__))
    parser.add_argument("folder", metavar="DIR", help="results folder of 'pcnav run'")
    parser.add_argument("--out", required=True, metavar="OUT",
                        help="folder to write trajectories.csv into: made if missing, else "
                        "an empty folder or one of pcnav's")
    parser.set_defaults(func=export)


def export(args: argparse.Namespace) -> int:
    from pcnav.experiment.folder import check_out_dir, output_folder
    from pcnav.experiment.results import open_results, write_trajectories_csv

    out = Path(args.out)
    check_out_dir(out)
    with open_results(args.folder) as results, output_folder(out):
        path, episodes = write_trajectories_csv(results, out / "trajectories.csv")
    print(f"trajectories: {path} ({episodes} episodes)")
    return 0
