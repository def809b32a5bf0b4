"""``pcnav world change blocked|shortcut``: a change pair, world A and the world B it
becomes after learning (pcnav.sim.change_pairs), for ``pcnav change``.

A is a world file (``--world``, or a bundled name) or a structured recipe's world
(``--recipe KIND --recipe-seed S [--scale K]``, pcnav.sim.recipes); ``blocked`` adds one
wall across the route A's optimum takes from starts 2-4 (for pcnav's body and the point
robot), leaving a detour; ``shortcut`` removes the wall whose removal shortens that route
the most. Both are written into the folder ``--out``: ``NAME-before.toml`` (A, named
NAME-before) and ``NAME.toml`` (B, named NAME), each with the command that remakes it.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

from pcnav.cli.options import described
from pcnav.cli.world_suite import header
from pcnav.errors import PcnavError
from pcnav.files import atomic_path


def register(sub: argparse._SubParsersAction) -> None:
    """``world change`` under the ``world`` command's sub-commands ``sub``."""
    parser = sub.add_parser("change", help="write a change pair: a world and the world it "
                            "becomes after learning (a blocked route or a shortcut)",
                            **described(__doc__))
    parser.add_argument("kind", choices=("blocked", "shortcut"),
                        help="blocked: a wall added across the learnt route (a detour); "
                             "shortcut: a wall removed")
    base = parser.add_mutually_exclusive_group(required=True)
    base.add_argument("--world", metavar="FILE", help="world A: a world file or bundled name")
    base.add_argument("--recipe", choices=("rooms", "serpentine", "u-trap", "large"),
                      help="world A: a structured recipe's world")
    parser.add_argument("--recipe-seed", type=int, default=0, metavar="S",
                        help="--recipe: its seed (default 0)")
    parser.add_argument("--scale", type=float, default=None, metavar="K",
                        help="--recipe: arena K times the paper's each way")
    parser.add_argument("--seed", type=int, required=True,
                        help="the change's seed (the same A and seed, the same B)")
    parser.add_argument("--name", required=True, help="the change's name: B's; A is NAME-before")
    parser.add_argument("--out", required=True, help="folder to write the two world files into")
    parser.set_defaults(func=write_change_pair)


def write_change_pair(args: argparse.Namespace) -> int:
    from pcnav.config import world_file
    from pcnav.sim.change_pairs import blocked_route, new_walls, opened_shortcut
    from pcnav.sim.recipes import RECIPES
    from pcnav.sim.world import check_name, load_world, to_toml

    out = Path(args.out)
    if not out.is_dir():
        raise PcnavError(f"--out {out}: no such folder")
    check_name(args.name, "--name")
    check_name(f"{args.name}-before", "--name")
    if args.world is not None:
        if args.scale is not None:
            raise PcnavError("--scale: only with --recipe")
        a = load_world(world_file(args.world))
        made = f"--world {args.world}"
    else:
        options = {} if args.scale is None else {"scale": args.scale}
        a = RECIPES[args.recipe](args.recipe_seed, **options)
        made = (f"--recipe {args.recipe} --recipe-seed {args.recipe_seed}"
                + ("" if args.scale is None else f" --scale {args.scale:g}"))
    change = blocked_route if args.kind == "blocked" else opened_shortcut
    b = change(a, args.seed, name=args.name)
    a = dataclasses.replace(a, name=f"{args.name}-before")
    command = f"change {args.kind} {made} --seed {args.seed} --name {args.name}"
    for world, role in ((a, "before"), (b, "after")):
        path = out / f"{world.name}.toml"
        with atomic_path(path) as tmp:
            tmp.write_text(to_toml(world, relative_to=out.resolve(), header=header(
                f"{command} --out DIR\nworld {role} the change")), encoding="utf-8")
    added, removed = len(new_walls(a, b)), len(new_walls(b, a))
    print(f"{out / (a.name + '.toml')}, {out / (b.name + '.toml')}: {b.name}, "
          f"{added} wall{'s' * (added != 1)} added, {removed} removed")
    return 0
