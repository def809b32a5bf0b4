"""``pcnav world generate|check|plot``: make, inspect and draw world files.

- ``generate --walls N --seed S --out FILE [--name NAME] [--wall-length L | LO:HI]
  [--random-starts N] [--random-goal] [--min-distance D]``: a random valid world
  (docs/model.md section 1), written as pcnav TOML; nothing is written on failure.
- ``recipe rooms|serpentine|u-trap|large --seed S --out FILE [--scale K] [--walls N]
  [--name NAME]``: a structured valid world (pcnav.sim.recipes), written as pcnav TOML.
- ``suite --seed S --out DIR [--structured [--per-kind N]]``: a whole evaluation suite
  (every clutter class of :data:`pcnav.sim.worldgen.SUITE_CLASSES`; with
  ``--structured``, N worlds of every kind of :data:`pcnav.sim.recipes.SUITE_KINDS` at
  both arena sizes), one TOML file per world and a README.md listing them with the
  command that remakes each; nothing is written on failure.
- ``change blocked|shortcut (--world FILE | --recipe KIND) --seed S --name NAME --out DIR``:
  a change pair for ``pcnav change``, world A and the world it becomes (a wall added
  across the learnt route, or removed), written as NAME-before.toml and NAME.toml
  (pcnav.cli.world_change).
- ``check FILE [--json] [--robot point|body]``: validate a world (pcnav TOML or the
  authors' XML) and print, per start, the minimum number of actions to the goal
  and the Euclidean shortest-path length (a lower bound).
- ``plot FILE --out PNG [--robot ...] [--cells]``: walls, starts, goal, the optimal
  path from every start and, with ``--cells``, the place-cell centres (the paper's Fig. 5);
  for the body, the gaps too narrow for it (that footprint fields see as walls).

Both use the paper's point robot by default, the robot of Table I (experiments/table1.toml),
so their minimum actions are the ``optimal_actions`` of its episodes.csv; ``--robot body``
gives pcnav's differential-drive body (its default corridor, as in navigate_dynamic.toml).
Every output names the robot it used.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from pcnav.cli.options import add_figure_options, described, figure_output
from pcnav.cli.world_change import register as register_change
from pcnav.cli.world_suite import header, write_suite
from pcnav.config import PlaceCellConfig, RobotConfig, WorldConfig, footprint_of, world_file
from pcnav.errors import PcnavError
from pcnav.files import atomic_path
from pcnav.geometry import Footprint
from pcnav.sim.worldgen import MIN_DISTANCE


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("world", help="generate, check or plot a world file",
                                   **described(__doc__))
    sub = parser.add_subparsers(dest="world_command", required=True)

    gen = sub.add_parser("generate", help="write a random valid world (pcnav TOML)",
                         description="write a random valid world (pcnav TOML)")
    gen.add_argument("--walls", type=int, required=True, help="number of interior walls")
    gen.add_argument("--seed", type=int, required=True, help="random seed (same seed, same world)")
    gen.add_argument("--out", required=True, help="world file to write (.toml)")
    gen.add_argument("--name", help="world name (default: walls<N>-seed<S>)")
    gen.add_argument("--wall-length", default=None, metavar="L | LO:HI",
                     help="length of every wall, or a range drawn uniformly per wall (m; "
                          "default 0.25, the paper's)")
    gen.add_argument("--random-starts", type=int, default=0, metavar="N",
                     help="draw N starts at random instead of the paper's four")
    gen.add_argument("--random-goal", action="store_true",
                     help="draw the goal at random instead of the paper's (0.5, 1.0)")
    gen.add_argument("--min-distance", type=float, default=MIN_DISTANCE, metavar="D",
                     help="least distance between random starts and the goal "
                          f"(m; default {MIN_DISTANCE:g})")
    gen.set_defaults(func=generate)

    recipe = sub.add_parser("recipe", help="write a structured valid world (pcnav TOML)",
                            description="write a structured valid world (pcnav TOML): rooms "
                            "with doors, a serpentine, a U trap, or a large arena of many walls")
    recipe.add_argument("kind", choices=("rooms", "serpentine", "u-trap", "large"))
    recipe.add_argument("--seed", type=int, required=True,
                        help="random seed (same seed, same world)")
    recipe.add_argument("--out", required=True, help="world file to write (.toml)")
    recipe.add_argument("--scale", type=float, default=None, metavar="K",
                        help="arena K times the paper's 2.2 m x 3.0 m each way (default 1; "
                             "large: 2)")
    recipe.add_argument("--walls", type=int, default=None, metavar="N",
                        help="serpentine: walls across (default 4); large: random walls "
                             "(default 20 K^2)")
    recipe.add_argument("--name", help="world name (default: the recipe's, its scale when "
                        "not 1 and its seed, e.g. rooms2x2-scale2-seed5)")
    recipe.set_defaults(func=write_recipe)

    suite = sub.add_parser("suite", help="write a whole evaluation suite of worlds")
    suite.add_argument("--seed", type=int, required=True,
                       help="suite seed: world k (from 0) is made with seed 1000 S + k "
                            "(--structured: world i of kind and size g, 1000 S + 125 g + i)")
    suite.add_argument("--out", required=True, help="folder to create for the suite")
    suite.add_argument("--structured", action="store_true",
                       help="structured worlds instead of random-wall clutter classes: rooms "
                            "with doors, serpentines, U traps and random walls at the "
                            "paper's density, each at 2.2 m x 3.0 m and 4.4 m x 6.0 m")
    suite.add_argument("--per-kind", type=int, default=None, metavar="N",
                       help="--structured: worlds per kind and arena size (default 5)")
    suite.set_defaults(func=write_suite)  # (pcnav.cli.world_suite)
    register_change(sub)  # world change (pcnav.cli.world_change)

    for name, helptext in (("check", "validate a world; print minimum actions per start"),
                           ("plot", "draw a world and its optimal paths to a PNG")):
        p = sub.add_parser(name, help=helptext, description=helptext)
        p.add_argument("file", help="world file: pcnav TOML or the authors' XML")
        p.add_argument("--robot", choices=("point", "body"), default="point",
                       help="'point' (default): the paper's point robot, as in Table I; "
                            "'body': pcnav's differential-drive body")
        if name == "check":
            p.add_argument("--json", action="store_true", help="print one JSON object")
            p.set_defaults(func=check)
        else:
            p.add_argument("--out", required=True,
                           help="figure to write: .png, .svg or .pdf (or see --format)")
            add_figure_options(p)
            p.add_argument("--cells", action="store_true",
                           help="draw the place cells (the world's CSV, else the uniform grid)")
            p.set_defaults(func=plot)


def _robot(args: argparse.Namespace) -> tuple[Footprint, float]:
    robot = RobotConfig(shape=args.robot)
    return footprint_of(robot), robot.step


def generate(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from pcnav.sim.world import check_name, to_toml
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
    lengths = _wall_length(args.wall_length)
    if not 0 <= args.min_distance < float("inf"):
        raise PcnavError(f"--min-distance {args.min_distance:g}: must be a finite number "
                         ">= 0 (m)")
    # The temporary first (an --out that cannot be written is refused before minutes of
    # work); then progress on a terminal, else one line as the first layout is drawn (the
    # request passed generate_world's checks): every layout is checked by the planner.
    with atomic_path(out) as tmp, tqdm(total=MAX_LAYOUTS, desc=f"{args.walls} walls, layouts "
                                       "tried", unit="layout", file=sys.stderr, leave=False,
                                       dynamic_ncols=True, disable=None) as bar:

        def drawn(layout: int) -> None:
            if layout == 1 and bar.disable:
                print(f"pcnav: world generate: drawing up to {MAX_LAYOUTS} layouts of "
                      f"{args.walls} walls, each checked by the planner from every start "
                      "(this can take minutes)", file=sys.stderr, flush=True)
            bar.update(layout - bar.n)

        world = generate_world(args.walls, args.seed, name=args.name, wall_length=lengths,
                               random_starts=args.random_starts, random_goal=args.random_goal,
                               min_distance=args.min_distance, progress=drawn)
        tmp.write_text(to_toml(world, relative_to=out.resolve().parent,
                               header=header(f"generate {_generate_options(args)}")),
                       encoding="utf-8")
    print(f"{out}: {world.name}, {len(world.walls)} walls")
    return 0


def write_recipe(args: argparse.Namespace) -> int:
    """One world of a structured recipe (pcnav.sim.recipes), written atomically."""
    from pcnav.sim.recipes import RECIPES
    from pcnav.sim.world import check_name, to_toml

    out = Path(args.out)
    if out.suffix.lower() != ".toml" or out.is_dir():
        raise PcnavError(f"--out {out}: a world is written as a .toml file")
    if not out.resolve().parent.is_dir():
        raise PcnavError(f"--out {out}: no such folder {out.parent}")
    if args.walls is not None and args.kind not in ("serpentine", "large"):
        raise PcnavError(f"--walls: {args.kind} has no wall count")
    if args.name is not None:
        check_name(args.name, "--name")
    options = {k: v for k, v in (("scale", args.scale), ("walls", args.walls)) if v is not None}
    with atomic_path(out) as tmp:
        world = RECIPES[args.kind](args.seed, **options, name=args.name)
        made = " ".join([args.kind, f"--seed {args.seed}"]
                        + [f"--{k} {v:g}" for k, v in options.items()]
                        + ([f"--name {args.name}"] if args.name else []))
        tmp.write_text(to_toml(world, relative_to=out.resolve().parent,
                               header=header(f"recipe {made}")), encoding="utf-8")
    print(f"{out}: {world.name}, {len(world.walls)} walls")
    return 0


def _generate_options(args: argparse.Namespace) -> str:
    """The options of ``world generate`` that remake the world, for its file's header."""
    options = [f"--walls {args.walls}"]
    if args.wall_length is not None:
        options.append(f"--wall-length {args.wall_length}")
    if args.random_starts:
        options.append(f"--random-starts {args.random_starts}")
    if args.random_goal:
        options.append("--random-goal")
    if (args.random_starts or args.random_goal) and args.min_distance != MIN_DISTANCE:
        options.append(f"--min-distance {args.min_distance:g}")
    options.append(f"--seed {args.seed}")
    if args.name:
        options.append(f"--name {args.name}")
    return " ".join(options)


def _wall_length(text: str | None) -> tuple[float, float] | None:
    """--wall-length: None, one length L, or a range LO:HI (m)."""
    if text is None:
        return None
    try:
        ends = tuple(float(part) for part in text.split(":"))
    except ValueError:
        ends = ()
    if len(ends) not in (1, 2) or not all(0 < e < float("inf") for e in ends):
        raise PcnavError(f"--wall-length {text!r}: expected a length L or a range LO:HI of "
                         "positive numbers (m)")
    return (ends[0], ends[-1])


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
    world = load_world(world_file(args.file), defaults=WorldConfig(), footprint=footprint,
                       step=step)
    summary = {"robot": args.robot, **_summary(world, footprint, step)}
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

    out, fmt, dpi = figure_output(args)
    footprint, step = _robot(args)
    world = load_world(world_file(args.file), defaults=WorldConfig(), footprint=footprint,
                       step=step)
    paths = [optimal_path(world, s, footprint, step) for s in world.starts]
    cells = None
    if args.cells:
        from pcnav.core.place_cells import PlaceCells

        cells = PlaceCells.for_world(PlaceCellConfig(), world).centres
    gaps = None
    if args.robot == "body":
        from pcnav.geometry import narrow_gaps

        gaps = narrow_gaps(world.map_segments(), world.wall_thickness, 2 * footprint.radius)
    fig, ax = plot_world(world, paths=paths, cells=cells, gaps=gaps)
    ax.set_title(f"{world.name}: optimal paths ({args.robot} robot)")
    save_figure(fig, out, dpi=dpi, fmt=fmt)
    print(f"{out}: {world.name}, {args.robot} robot, minimum actions "
          + ", ".join(str(len(p) - 1) for p in paths))
    return 0
