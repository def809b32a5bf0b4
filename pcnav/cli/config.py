"""``pcnav config [CONFIG.toml] [--set section.key=value]...``: print the resolved config.

The output is itself a valid config file: every key, its value (the default unless
the file or a --set changes it) and what it means, in metres, radians and events.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import typing

from pcnav.config import Config, load_config


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("config", help="print every config key with its value "
                                   "and meaning", description=__doc__.splitlines()[0])
    parser.add_argument("config", nargs="?", help="experiment config (default: the defaults)")
    parser.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                        dest="overrides", help="override any config value (repeatable)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    print(to_toml(load_config(args.config, args.overrides)), end="")
    return 0


def to_toml(cfg: Config | None = None) -> str:
    """``cfg`` (default: all defaults) as a TOML config file, each key with its meaning."""
    cfg = cfg or Config()
    data = cfg.to_dict()
    lines = []
    for section in dataclasses.fields(Config):
        cls = typing.get_type_hints(Config)[section.name]
        lines.append(f"[{section.name}]  # {cls.__doc__.strip().splitlines()[0]}")
        for f in dataclasses.fields(cls):
            lines.append(f"{f.name} = {json.dumps(data[section.name][f.name])}  "
                         f"# {f.metadata['doc']}")
        lines.append("")
    return "\n".join(lines)
