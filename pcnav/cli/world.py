"""``pcnav world generate|check|plot``: make, inspect and draw world files.

- ``generate --walls N --seed S --out FILE [--name NAME]``: a random valid world
  (MODEL.md section 1), written as pcnav TOML; nothing is written on failure.
- ``check FILE [--json] [--robot point|body]``: validate a world (pcnav TOML or the
  authors' XML) and print, per start, the minimum number of actions to the goal
  and the Euclidean shortest-path length (a lower bound).
- ``plot FILE --out PNG [--robot ...] [--cells]``: walls, starts, goal, the optimal
  path from every start and, with ``--cells``, the place-cell centres (the paper's Fig. 5).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from pcnav.config import PlaceCellConfig, RobotConfig, WorldConfig
from pcnav.errors import PcnavError
from pcnav.geometry import Footprint


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("world", help="generate, check or plot a world file",
                                   description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="world_command", required=True)

    gen = sub.add_parser("generate", help="write a random valid world (pcnav TOML)")
    gen.add_argument("--walls", type=int, required=True, help="number of interior walls")
    gen.add_argument("--seed", type=int, required=True, help="random seed (same seed, same world)")
    gen.add_argument("--out", required=True, help="world file to write (.toml)")
    gen.add_argument("--name", help="world name (default: walls<N>-seed<S>)")
    gen.set_defaults(func=generate)

    for name, helptext in (("check", "validate a world; print minimum actions per start"),
                           ("plot", "draw a world and its optimal paths to a PNG")):
        p = sub.add_parser(name, help=helptext)
        p.add_argument("file", help="world file: pcnav TOML or the authors' XML")
        p.add_argument("--robot", choices=("point", "body"), default="body",
                       help="'point': the paper's point robot; 'body' (default): pcnav's robot")
        if name == "check":
            p.add_argument("--json", action="store_true", help="print one JSON object")
            p.set_defaults(func=check)
        else:
            p.add_argument("--out", required=True, help="PNG file to write")
            p.add_argument("--cells", action="store_true",
                           help="draw the place cells (the world's CSV, else the uniform grid)")
            p.set_defaults(func=plot)


def _robot(args: argparse.Namespace) -> tuple[Footprint, float]:
    robot = RobotConfig(shape=args.robot)
    return Footprint.of(robot), robot.step


def generate(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from pcnav.sim.world import check_name, save_world
    from pcnav.sim.worldgen import MAX_LAYOUTS, generate_world

    out = Path(args.out)
    if out.suffix.lower() != ".toml":
        raise PcnavError(f"--out {out}: a generated world is written as .toml")
    if out.is_dir():
        raise PcnavError(f"--out {out}: is a folder, not a world file")
    if not out.resolve().parent.is_dir():
        raise PcnavError(f"--out {out}: no such folder {out.parent}")
    if args.seed < 0:
        raise PcnavError(f"--seed {args.seed}: must be >= 0")
    if args.name is not None:
        check_name(args.name, "--name")
    # Progress on a terminal: every layout drawn is checked by the planner from every start.
    with tqdm(total=MAX_LAYOUTS, desc=f"{args.walls} walls, layouts tried", unit="layout",
              file=sys.stderr, leave=False, dynamic_ncols=True, disable=None) as bar:
        world = generate_world(args.walls, args.seed, name=args.name,
                               progress=lambda layout: bar.update(layout - bar.n))
    name = f" --name {args.name}" if args.name else ""
    save_world(world, out, header=(
        f"pcnav world file, made by: pcnav world generate --walls {args.walls} "
        f"--seed {args.seed}{name}\nvalid for pcnav's body robot and the point robot"))
    print(f"{out}: {world.name}, {len(world.walls)} walls")
    return 0


def _summary(world, footprint: Footprint, step: float) -> dict:
    from pcnav.sim.planner import euclidean_shortest, min_actions

    starts = [{"xy": [float(x), float(y)],
               "min_actions": min_actions(world, (x, y), footprint, step),
               "euclidean_m": round(euclidean_shortest(world, (x, y), footprint), 6)}
              for x, y in world.starts]
    return {"world": world.name, "starts": starts}


def check(args: argparse.Namespace) -> int:
    from pcnav.sim.world import load_world

    footprint, step = _robot(args)
    world = load_world(args.file, defaults=WorldConfig(), footprint=footprint, step=step)
    summary = _summary(world, footprint, step)
    if args.json:
        print(json.dumps(summary))
        return 0
    print(f"{world.name}: {len(world.walls)} walls, robot {args.robot}, "
          f"goal ({world.goal[0]:g}, {world.goal[1]:g}) within {world.goal_radius:g} m")
    print("start  x       y       min_actions  euclidean_m  (actions x step)")
    for k, s in enumerate(summary["starts"], start=1):
        print(f"{k:<6} {s['xy'][0]:<7g} {s['xy'][1]:<7g} {s['min_actions']:<12d} "
              f"{s['euclidean_m']:<12.4f} {s['min_actions'] * step:.2f}")
    return 0


def plot(args: argparse.Namespace) -> int:
    from pcnav.report.plots import plot_world, save_figure
    from pcnav.sim.planner import optimal_path
    from pcnav.sim.world import load_world

    out = Path(args.out)
    if out.suffix.lower() != ".png":
        raise PcnavError(f"--out {out}: expected a .png file")
    if not out.resolve().parent.is_dir():
        raise PcnavError(f"--out {out}: no such folder {out.parent}")
    footprint, step = _robot(args)
    world = load_world(args.file, defaults=WorldConfig(), footprint=footprint, step=step)
    paths = [optimal_path(world, s, footprint, step) for s in world.starts]
    cells = None
    if args.cells:
        from pcnav.core.place_cells import PlaceCells

        cells = PlaceCells.for_world(PlaceCellConfig(), world).centres
    fig, ax = plot_world(world, paths=paths, cells=cells)
    ax.set_title(f"{world.name}: optimal paths ({args.robot} robot)")
    save_figure(fig, out)
    print(f"{out}: {world.name}, minimum actions "
          + ", ".join(str(len(p) - 1) for p in paths))
    return 0
