"""``pcnav run CONFIG.toml``: the paper's experiment end to end (a resumable sweep).

A config with ``[protocol] kind = "detours"`` runs the Fig. 4 experiment instead
(pcnav.studies.detours); its exit status is 1 when the path-matrix property fails. A
config with a ``[change]`` section runs its change study, as ``pcnav change`` does
(pcnav.studies.change; ``--no-figures`` aside, the flags below apply).

Flags map onto config keys (checked like values in the file): ``--trials`` ->
protocol.trials, ``--world`` (repeatable, replaces the list) -> protocol.worlds,
``--budget`` (repeatable, replaces the list) -> protocol.budgets (and
protocol.budget_scale = "fixed": every world replays it as given), ``--motion`` ->
robot.motion, ``--seed`` -> protocol.seed. They are applied after every ``--set``.
"""

from __future__ import annotations

import argparse

from pcnav.cli.config import sections
from pcnav.cli.options import described, parse_budget, parse_workers, results_folder
from pcnav.config import config_file, load_config, parse_override, world_file


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "run", help="run an experiment config (a resumable sweep of trials)",
        **described(__doc__))
    parser.add_argument("config", help="experiment config (TOML), or the name of a bundled one "
                        "(pcnav list), e.g. table1")
    parser.add_argument("--out", help="results folder (default: results/<config stem>): a new "
                        "or empty folder, or one pcnav wrote before; rerunning into it skips "
                        "the trials already stored")
    parser.add_argument("--trials", help="trials per world and budget (protocol.trials)")
    parser.add_argument("--workers", help="local worker processes (default: number of cores)")
    parser.add_argument("--world", action="append", metavar="PATH",
                        help="world file, pcnav TOML or the authors' XML, or the name of a "
                             "bundled one, e.g. M104 (repeatable; replaces protocol.worlds)")
    parser.add_argument("--budget", action="append", metavar="B",
                        help="replay events between episodes, e.g. 16e6 (repeatable; "
                             "replaces protocol.budgets and sets protocol.budget_scale = "
                             "'fixed': every world replays B as given, whatever its place "
                             "cells)")
    parser.add_argument("--motion", metavar="{kinematic,dynamic}",
                        help="how the robot moves (robot.motion)")
    parser.add_argument("--seed", help="experiment seed (protocol.seed)")
    parser.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                        dest="overrides", help="override any config value (repeatable)")
    parser.add_argument("--scheduler", metavar="ADDRESS",
                        help="run the trials on a Dask cluster, e.g. tcp://host:8786")
    parser.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.set_defaults(func=run)


def flag_overrides(args: argparse.Namespace) -> list:
    """The config overrides of the command's flags (see ``load_config``), after every --set."""
    overrides = list(args.overrides)
    if args.trials is not None:
        overrides.append((*parse_override(f"protocol.trials={args.trials}"),
                          f"--trials {args.trials}"))
    if args.seed is not None:
        overrides.append((*parse_override(f"protocol.seed={args.seed}"), f"--seed {args.seed}"))
    if args.motion is not None:
        overrides.append(("robot", "motion", args.motion, f"--motion {args.motion}"))
    if args.world:
        # --world paths are the user's, relative to the working directory, or bundled names.
        overrides.append(("protocol", "worlds", [str(world_file(w).resolve()) for w in args.world],
                          " ".join(f"--world {w}" for w in args.world)))
    if args.budget:
        given = " ".join(f"--budget {b}" for b in args.budget)
        overrides.append(("protocol", "budgets", [parse_budget(b) for b in args.budget], given))
        overrides.append(("protocol", "budget_scale", "fixed", given))
    return overrides


def run(args: argparse.Namespace) -> int:
    from pcnav.experiment.sweep import run_sweep  # the sweep pulls in PyBullet and numba

    config_path = config_file(args.config)
    workers = parse_workers(args.workers)
    out = results_folder(args.out, config_path)
    if "change" in sections(config_path):  # a change config: its study (pcnav change)
        from pcnav.cli.change import run_change_config

        return run_change_config(config_path, flag_overrides(args), out, workers,
                                 args.scheduler, progress=not args.no_progress)
    cfg = load_config(config_path, flag_overrides(args))
    if cfg.protocol.kind == "detours":
        from pcnav.studies.detours import run_detours_experiment

        results = run_detours_experiment(cfg, out)
        for r in results:
            print(f"{r.name}: strongest connection at the detour cell {r.error_deg:.1f} deg "
                  f"off the route ({'holds' if r.holds else 'fails'})")
        print(f"table: {out / 'detours.md'}\nfigure: {out / 'figures' / 'detours.png'}")
        return 0 if all(r.holds for r in results) else 1
    run_sweep(cfg, out, source=str(config_path), workers=workers, scheduler=args.scheduler,
              figures=not args.no_figures, progress=not args.no_progress)
    return 0
