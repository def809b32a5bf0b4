"""``pcnav config [CONFIG.toml] [--set section.key=value]...``: print the resolved config.

The output is itself a valid config file: every key, its value (the default unless
the file or a --set changes it) and what it means, in metres, radians and events.
"""

from __future__ import annotations

import argparse

from pcnav.cli.options import described
from pcnav.config import load_config
from pcnav.experiment.records import to_toml


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("config", help="print every config key with its value "
                                   "and meaning", **described(__doc__))
    parser.add_argument("config", nargs="?", help="experiment config (default: the defaults)")
    parser.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                        dest="overrides", help="override any config value (repeatable)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    print(to_toml(load_config(args.config, args.overrides)), end="")
    return 0
