"""The pcnav command line: experiments, worlds, animations and the studies beyond them.

Bad input (a ``PcnavError``) prints one line, ``pcnav: error: ...``, and exits 2.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from pcnav import __version__
from pcnav.cli.options import described
from pcnav.errors import PcnavError

COMMANDS = (
    "pcnav.cli.run",
    "pcnav.cli.world",
    "pcnav.cli.animate",
    "pcnav.cli.config",
    "pcnav.cli.stuck",
    "pcnav.cli.budget_curve",
    "pcnav.cli.noise_sweep",
    "pcnav.cli.generalization",
    "pcnav.cli.compare",
    "pcnav.cli.listing",
    "pcnav.cli.plot",
    "pcnav.cli.export",
)
"""Modules that each add one sub-command through ``register(subparsers)``."""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="pcnav", **described(__doc__))
    parser.add_argument("--version", action="version", version=f"pcnav {__version__}")
    subparsers = parser.add_subparsers(dest="command", required=True)
    for name in COMMANDS:
        importlib.import_module(name).register(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except PcnavError as err:
        print(f"pcnav: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("pcnav: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
