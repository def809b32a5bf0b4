"""``pcnav config [CONFIG.toml] [--set section.key=value]...``: print the resolved config.

The output is itself a valid config file: every key, its value (the default unless
the file or a --set changes it) and what it means, in metres, radians and events. A
compare-rl config is printed with its [rl] section, a change config with its [change]
section, each resolved as its study reads it.
"""

from __future__ import annotations

import argparse

from pcnav.cli.options import described
from pcnav.config import config_file, load_config
from pcnav.experiment.records import to_toml
from pcnav.files import tomllib


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("config", help="print every config key with its value "
                                   "and meaning", **described(__doc__))
    parser.add_argument("config", nargs="?", help="experiment config (default: the defaults)")
    parser.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                        dest="overrides", help="override any config value (repeatable)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    found = {} if args.config is None else sections(args.config)
    if "rl" in found:
        from pcnav.studies.compare_rl_units import load_study

        cfg, rl = load_study(args.config, args.overrides)
        print(to_toml(cfg, {"rl": rl}), end="")
    elif "change" in found:
        from pcnav.studies.change_config import load_study as load_change

        cfg, study = load_change(args.config, args.overrides)
        print(to_toml(cfg, {"change": study.section}), end="")
    else:
        print(to_toml(load_config(args.config, args.overrides)), end="")
    return 0


def sections(path: str) -> dict:
    """The file's top-level tables ({} if it cannot be read: load_config then says why)."""
    try:
        return tomllib.loads(config_file(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError, RecursionError):
        return {}
