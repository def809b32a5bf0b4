"""What several commands share: flags parsed once into numbers, the default results
folder, the options of the study commands, and the one body of every study command
(budget-curve, noise-sweep, generalization, compare-rl: :func:`run_study_command`, for
any study of the study contract).

A flag's parsed value reaches the config as a ``(section, key, value)`` override (see
:func:`pcnav.config.load_config`), checked there like a value in the file.
"""

from __future__ import annotations

import argparse
import math
import re
from pathlib import Path

from pcnav.errors import PcnavError


def described(doc: str) -> dict:
    """``add_parser`` keywords for a command documented by its module docstring: the
    whole docstring as its help's description, line breaks kept, reST markup removed."""
    text = re.sub(r":\w+:`([^`]*)`", r"\1", doc)
    text = re.sub(r"``([^`]*)``", r"\1", text)
    return {"description": text.strip(), "formatter_class": argparse.RawDescriptionHelpFormatter}


def integer(flag: str, text: str) -> int:
    """A whole-number flag's value."""
    try:
        return int(text)
    except ValueError:
        raise PcnavError(f"{flag} {text!r}: not an integer") from None


FIGURE_FORMATS = ("png", "svg", "pdf")
"""The formats of every figure command's ``--out`` (``--format``)."""


def add_figure_options(parser: argparse.ArgumentParser, default_dpi: int = 150) -> None:
    """``--format`` and ``--dpi`` of a command that writes one figure to ``--out``."""
    parser.add_argument("--format", choices=FIGURE_FORMATS,
                        help="figure format (default: --out's extension); --out gets its extension "
                             "when it ends in none of these")
    parser.add_argument("--dpi", metavar="N", default=str(default_dpi),
                        help=f"resolution in dots per inch, 30-1200 (default {default_dpi}); "
                             "pdf and svg keep their lines and text vector")


def figure_output(args: argparse.Namespace) -> tuple[Path, str, int]:
    """A figure command's file, format and dpi, from ``--out``, ``--format``, ``--dpi``."""
    out = Path(args.out)
    suffix = out.suffix.lower().lstrip(".")
    fmt = args.format or suffix
    if suffix in FIGURE_FORMATS and suffix != fmt:
        raise PcnavError(f"--out {out}: a .{suffix} file, but --format {fmt}")
    if fmt not in FIGURE_FORMATS:
        raise PcnavError(f"--out {out}: must end in "
                         + ", ".join("." + f for f in FIGURE_FORMATS))
    if suffix != fmt:
        out = out.with_name(f"{out.name}.{fmt}")
    dpi = integer("--dpi", args.dpi)
    if not 30 <= dpi <= 1200:
        raise PcnavError(f"--dpi {dpi}: must be 30-1200")
    if not out.resolve().parent.is_dir():
        raise PcnavError(f"--out {out}: no such folder {out.resolve().parent}")
    return out, fmt, dpi


def number(flag: str, text: str) -> float:
    """A numeric flag's value."""
    try:
        return float(text)
    except ValueError:
        raise PcnavError(f"{flag} {text!r}: not a number") from None


def parse_budget(text: str) -> int:
    """A --budget value: a whole number of replay events, written 16000000 or 16e6."""
    value = number("--budget", text)
    if not math.isfinite(value) or not value.is_integer():
        raise PcnavError(f"--budget {text!r}: must be a whole number of replay events")
    return int(value)


MAX_WORKERS = 256
"""The most local worker processes (each holds its own PyBullet clients, ~230 MB)."""


def parse_workers(text: str | None) -> int | None:
    """A --workers value: None (the default, one per core) or a whole number in
    1..MAX_WORKERS."""
    if text is None:
        return None
    workers = integer("--workers", text)
    if workers < 1:
        raise PcnavError(f"--workers {workers}: must be >= 1")
    if workers > MAX_WORKERS:
        raise PcnavError(f"--workers {workers}: must be <= {MAX_WORKERS}")
    return workers


def results_folder(out: str | None, config: str | Path) -> Path:
    """--out, or by default ``results/<config stem>``."""
    return Path(out) if out else Path("results") / Path(config).stem


def add_study_options(parser: argparse.ArgumentParser) -> None:
    """--out, --scheduler, --set, --tables-only and --no-progress, as every study command
    has them."""
    parser.add_argument("--out", help="results folder (default: results/<config stem>): a new "
                        "or empty folder, or one pcnav wrote before")
    parser.add_argument("--scheduler", metavar="ADDRESS",
                        help="run the study on a Dask cluster, e.g. tcp://host:8786")
    parser.add_argument("--set", action="append", default=[], dest="overrides",
                        metavar="SECTION.KEY=VALUE", help="override any config value "
                        "(repeatable)")
    parser.add_argument("--tables-only", action="store_true",
                        help="run nothing: write the table and figure from stored results")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def add_variant_sweep_options(parser: argparse.ArgumentParser, variant: str) -> None:
    """The options of the study commands that run one sweep per variant of a config."""
    parser.add_argument("--workers", help="local worker processes (default: number of cores)")
    parser.add_argument("--trials", help=f"trials per world, budget and {variant} "
                        "(protocol.trials)")
    add_study_options(parser)


def run_study_command(args: argparse.Namespace, study, flags: list = (), *,
                      what: str) -> int:
    """The body of the command of a study of the study contract
    (pcnav.studies.contract.Study): its config read once (with --set, --trials and the
    command's ``flags``), then its runs (or, with --tables-only, only its table and
    figure from what is stored) in --out, on --workers or the Dask cluster at
    --scheduler; prints where the table and figure are. ``flags``: the command's own
    flags as overrides, (section, key, value, flag) tuples."""
    from pcnav.studies.contract import run_study, study_folder, write_study

    overrides = list(args.overrides)
    if args.trials is not None:
        overrides.append(("protocol", "trials", integer("--trials", args.trials),
                          f"--trials {args.trials}"))
    cfg, section = study.load(args.config, overrides + list(flags))
    workers = parse_workers(args.workers)
    out = results_folder(args.out, args.config)
    if args.tables_only:
        from pcnav.experiment.folder import check_out_dir

        check_out_dir(out, study=True)  # its tables go only into a folder of pcnav's
        paths = write_study(study, study_folder(study, out, cfg, section))
    else:
        paths = run_study(study, cfg, out, section=section, source=args.config,
                          workers=workers, scheduler=args.scheduler,
                          progress=not args.no_progress)
    print(f"{what}: " + ", ".join(map(str, paths)))
    return 0
