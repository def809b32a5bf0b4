"""``pcnav run CONFIG.toml``: the paper's experiment end to end (a resumable sweep).

A config with ``[protocol] kind = "detours"`` runs the Fig. 4 experiment instead
(pcnav.detours); its exit status is 1 when the path-matrix property fails.

Flags map onto config keys (checked like values in the file): ``--trials`` ->
protocol.trials, ``--world`` (repeatable, replaces the list) -> protocol.worlds,
``--budget`` (repeatable, replaces the list) -> protocol.budgets, ``--motion`` ->
robot.motion, ``--seed`` -> protocol.seed. They are applied after every ``--set``.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from pcnav.config import load_config
from pcnav.errors import PcnavError


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "run", help="run an experiment config (a resumable sweep of trials)",
        description=__doc__.splitlines()[0])
    parser.add_argument("config", help="experiment config (TOML)")
    parser.add_argument("--out", help="results folder (default: results/<config stem>); "
                        "rerunning into it skips the trials already stored")
    parser.add_argument("--trials", help="trials per world and budget (protocol.trials)")
    parser.add_argument("--workers", help="local worker processes (default: number of cores)")
    parser.add_argument("--world", action="append", metavar="PATH",
                        help="world file, pcnav TOML or the authors' XML (repeatable; "
                             "replaces protocol.worlds)")
    parser.add_argument("--budget", action="append", metavar="B",
                        help="replay events between episodes, e.g. 16e6 (repeatable; "
                             "replaces protocol.budgets)")
    parser.add_argument("--motion", help="kinematic or dynamic (robot.motion)")
    parser.add_argument("--seed", help="experiment seed (protocol.seed)")
    parser.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                        dest="overrides", help="override any config value (repeatable)")
    parser.add_argument("--scheduler", metavar="ADDRESS",
                        help="run the trials on a Dask cluster, e.g. tcp://host:8786")
    parser.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.set_defaults(func=run)


def add_variant_sweep_options(parser: argparse.ArgumentParser, variant: str) -> None:
    """The options of the commands that run one sweep per variant of a config
    (budget-curve: per strategy; noise-sweep: per noise level)."""
    parser.add_argument("--out", help="results folder (default: results/<config stem>)")
    parser.add_argument("--workers", help="local worker processes (default: number of cores)")
    parser.add_argument("--trials", help=f"trials per world, budget and {variant} "
                        "(protocol.trials)")
    parser.add_argument("--set", action="append", default=[], dest="overrides",
                        metavar="SECTION.KEY=VALUE", help="override any config value "
                        "(repeatable)")
    parser.add_argument("--tables-only", action="store_true",
                        help="run nothing: write the table and figure from stored results")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def run_variant_sweep_command(args: argparse.Namespace, variant_overrides: list[str], *,
                              run, write, variants_of, what: str) -> int:
    """The body of a command made with :func:`add_variant_sweep_options`: load the config
    (with --set, --trials and ``variant_overrides``), then run (or, with --tables-only,
    only tabulate) the sweeps into --out; prints where the table and figure are.

    run(cfg, out, source=, workers=, progress=) and write(out, variants) return the paths
    written; variants_of(cfg) lists the config's variants."""
    overrides = list(args.overrides)
    if args.trials is not None:
        overrides.append(f"protocol.trials={args.trials}")
    cfg = load_config(args.config, overrides + variant_overrides)
    workers = parse_workers(args.workers)
    out = Path(args.out) if args.out else Path("results") / Path(args.config).stem
    if args.tables_only:
        paths = write(out, variants_of(cfg))
    else:
        paths = run(cfg, out, source=args.config, workers=workers,
                    progress=not args.no_progress)
    print(f"{what}: " + ", ".join(map(str, paths)))
    return 0


def parse_budget(text: str) -> str:
    """A --budget value as a TOML literal; accepts 16e6."""
    try:
        value = float(text)
    except ValueError:
        raise PcnavError(f"--budget {text!r}: not a number") from None
    if not math.isfinite(value) or not value.is_integer():
        raise PcnavError(f"--budget {text!r}: must be a whole number of replay events")
    return str(int(value))


def flag_overrides(args: argparse.Namespace) -> list[str]:
    """The ``section.key=value`` overrides of the command's flags, after every --set."""
    overrides = list(args.overrides)
    if args.trials is not None:
        overrides.append(f"protocol.trials={args.trials}")
    if args.seed is not None:
        overrides.append(f"protocol.seed={args.seed}")
    if args.motion is not None:
        overrides.append(f"robot.motion={json.dumps(args.motion)}")
    if args.world:
        # --world paths are the user's, relative to the working directory.
        worlds = [str(Path(w).resolve()) for w in args.world]
        overrides.append(f"protocol.worlds={json.dumps(worlds)}")
    if args.budget:
        overrides.append(f"protocol.budgets=[{', '.join(parse_budget(b) for b in args.budget)}]")
    return overrides


def parse_workers(text: str | None) -> int | None:
    """A --workers value: None (the default, one per core) or a whole number >= 1."""
    if text is None:
        return None
    try:
        workers = int(text)
    except ValueError:
        raise PcnavError(f"--workers {text!r}: not an integer") from None
    if workers < 1:
        raise PcnavError(f"--workers {workers}: must be >= 1")
    return workers


def run(args: argparse.Namespace) -> int:
    from pcnav.experiment import run_sweep  # the runner pulls in PyBullet and numba

    config_path = Path(args.config)
    cfg = load_config(config_path, flag_overrides(args))
    workers = parse_workers(args.workers)
    out = Path(args.out) if args.out else Path("results") / config_path.stem
    if cfg.protocol.kind == "detours":
        from pcnav.detours import run_detours_experiment

        results = run_detours_experiment(cfg, out)
        for r in results:
            print(f"{r.name}: strongest connection at the detour cell {r.error_deg:.1f} deg "
                  f"off the route ({'holds' if r.holds else 'fails'})")
        print(f"table: {out / 'detours.md'}\nfigure: {out / 'figures' / 'detours.png'}")
        return 0 if all(r.holds for r in results) else 1
    run_sweep(cfg, out, source=str(config_path), workers=workers, scheduler=args.scheduler,
              figures=not args.no_figures, progress=not args.no_progress)
    return 0
