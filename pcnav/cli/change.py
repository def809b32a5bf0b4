"""``pcnav change CONFIG``: worlds that change after learning (pcnav.studies.change).

Each trial learns on world A (``protocol.worlds``) for ``[change] before`` episodes, then
goes on in world B (``[change] worlds``, or A with ``add_walls`` and ``remove_walls``)
for ``after`` episodes: the same learner, place cells and path matrix, only the walls
change. One trial per change, variant (replay strategy, familiarity, O_ij kept or
recomputed at the change), budget and trial index, each stored whole in
``OUT/units.sqlite`` as it ends (rerunning runs only the missing ones), then
``change.csv`` (one row per episode after the change), ``change.md`` and
``figures/change.png`` in OUT. ``--strategy``, ``--familiarity`` and ``--inhibitor``
(each repeatable) replace ``[change] strategies``, ``familiarity`` and ``inhibitor``;
``--trials`` sets protocol.trials; ``--tables-only`` runs nothing and tabulates what is
stored. Bad input (a change outside the trial, a B in which a start cannot reach the
goal, worlds of different arenas) is refused before anything is written.
"""

from __future__ import annotations

import argparse
import typing

from pcnav.cli.options import add_variant_sweep_options, described, run_study_command
from pcnav.config import ReplayStrategy


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "change", help="worlds that change after learning: detours and shortcuts, strategy "
        "by strategy", **described(__doc__))
    parser.add_argument("config", help="change config (TOML), e.g. experiments/change.toml")
    parser.add_argument("--strategy", action="append",
                        metavar="{" + ",".join(typing.get_args(ReplayStrategy)) + "}",
                        help="replay strategy (repeatable; replaces [change] strategies)")
    parser.add_argument("--familiarity", action="append", choices=("off", "on"),
                        help="learning.familiarity of the variants (repeatable; replaces "
                             "[change] familiarity)")
    parser.add_argument("--inhibitor", action="append", choices=("keep", "recompute"),
                        help="O_ij at the change (repeatable; replaces [change] inhibitor)")
    add_variant_sweep_options(parser, "change and variant")
    parser.set_defaults(func=change)


def change(args: argparse.Namespace) -> int:
    from pcnav.studies.change import CHANGE

    flags = [("change", key, values, " ".join(f"--{flag} {v}" for v in given))
             for key, flag, given, values in (
                 ("strategies", "strategy", args.strategy, args.strategy),
                 ("familiarity", "familiarity", args.familiarity,
                  [v == "on" for v in args.familiarity or ()]),
                 ("inhibitor", "inhibitor", args.inhibitor, args.inhibitor))
             if given]
    return run_study_command(args, CHANGE, flags, what="change")


def run_change_config(config, overrides: list, out, workers: int | None, scheduler: str | None,
                      *, progress: bool = True) -> int:
    """``pcnav run`` of a change config: the study, as ``pcnav change`` runs it."""
    from pcnav.studies.change import CHANGE
    from pcnav.studies.contract import run_study

    cfg, section = CHANGE.load(config, overrides)
    paths = run_study(CHANGE, cfg, out, section=section, source=str(config), workers=workers,
                      scheduler=scheduler, progress=progress)
    print("change: " + ", ".join(map(str, paths)))
    return 0
