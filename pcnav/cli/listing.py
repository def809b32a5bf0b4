"""``pcnav list``: the experiment configs and worlds bundled with pcnav.

Each one runs by its name from any folder: ``pcnav run table1``, ``--world M104``.
"""

from __future__ import annotations

import argparse

from pcnav.cli.options import described
from pcnav.config import bundled


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("list", help="list the bundled experiment configs and worlds",
                                   **described(__doc__))
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    for kind, found, usage in (("experiments", bundled.configs(), "pcnav run NAME"),
                               ("worlds", bundled.worlds(), "--world NAME")):
        print(f"{kind} ({usage}), in {bundled.folder(kind)}:")
        width = max(map(len, found), default=0)
        for name, path in found.items():
            print(f"  {name:<{width}}  {bundled.first_comment(path)}".rstrip())
    return 0
