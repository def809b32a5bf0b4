"""``pcnav world suite --seed S --out DIR [--structured [--per-kind N]]``: a whole suite
of worlds in a new folder, one TOML file per world and a README.md listing each world
with the one command that remakes it alone; nothing is written on failure.

- the clutter suite (default): 3 worlds per clutter class of random walls
  (:data:`pcnav.sim.worldgen.SUITE_CLASSES`), world k (from 0) of seed 1000 S + k;
- ``--structured``: N worlds (default 5) of every kind of
  :data:`pcnav.sim.recipes.SUITE_KINDS` (rooms with doors, a serpentine, a U trap,
  random walls at the paper's density) at 2.2 m x 3.0 m and 4.4 m x 6.0 m, world i of
  kind and size g of seed 1000 S + 125 g + i (:func:`pcnav.sim.recipes.structured_suite`).
"""

from __future__ import annotations

import argparse
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from pcnav.errors import PcnavError
from pcnav.files import temporary_name
from pcnav.sim.worldgen import MIN_DISTANCE

VALID = "valid for pcnav's body robot and the point robot"
"""Every generated world's second header line."""


def header(command: str) -> str:
    """A generated world file's header: the ``pcnav world`` command that made it."""
    return f"pcnav world file, made by: pcnav world {command}\n{VALID}"


@dataclass(frozen=True)
class Member:
    """One world of a suite as it is written: its name, its generator, the options of
    the command that remakes it (``pcnav world <command>``) and its README row."""

    name: str
    generate: Callable
    command: str
    row: Callable  # row(world) -> one line of the README's table


def write_suite(args: argparse.Namespace) -> int:
    """Generate every world of the suite into a new folder, atomically."""
    import shutil
    import tempfile

    from tqdm import tqdm

    from pcnav.sim.world import save_world

    out = Path(args.out)
    if out.exists():
        raise PcnavError(f"--out {out}: already exists (a suite is written into a new folder)")
    if not out.resolve().parent.is_dir():
        raise PcnavError(f"--out {out}: no such folder {out.parent}")
    if args.per_kind is not None and not args.structured:
        raise PcnavError("--per-kind: only a --structured suite has kinds")
    members, readme = (structured_suite(args.seed, args.per_kind, out.name) if args.structured
                       else clutter_suite(args.seed, out.name))
    try:
        tmp = Path(tempfile.mkdtemp(prefix=temporary_name(out.name), dir=out.resolve().parent))
    except OSError as err:
        raise PcnavError(f"--out {out}: cannot write ({err.strerror})") from None
    try:
        rows = []
        for member in tqdm(members, desc=f"suite seed {args.seed}", unit="world"):
            world = member.generate()
            save_world(world, tmp / f"{member.name}.toml", header=header(member.command))
            rows.append(member.row(world))
        (tmp / "README.md").write_text(readme + "\n".join(rows) + "\n", encoding="utf-8")
        umask = os.umask(0)
        os.umask(umask)
        tmp.chmod(0o777 & ~umask)  # a folder as mkdir makes it, not mkdtemp's private 0700
        tmp.rename(out)
    except BaseException as err:
        shutil.rmtree(tmp, ignore_errors=True)
        if isinstance(err, OSError):  # (it names the temporary folder, not --out)
            raise PcnavError(f"--out {out}: cannot write ({err.strerror})") from None
        raise
    print(f"{out}: {len(members)} worlds")
    return 0


def clutter_suite(seed: int, folder: str) -> tuple[list[Member], str]:
    """The random-wall suite of ``seed``: its members, and its README above the rows."""
    from pcnav.sim.worldgen import SUITE_CLASSES, SUITE_WORLDS_PER_CLASS, suite

    def row(m, points: str) -> Callable:
        return lambda world: (f"| {m.name} | {m.walls} | {m.wall_length:g} | {points} | "
                              f"`pcnav world generate {m.command()}` |")

    members = [Member(m.name, m.generate, f"generate {m.command()}",
                      row(m, "random" if m.random_points else "the paper's"))
               for m in suite(seed)]
    classes = ", ".join("no walls" if n == 0 else f"{n} x {length:g} m"
                        for n, length in SUITE_CLASSES)
    return members, (
        f"# World suite, seed {seed}\n\n"
        f"Made by `pcnav world suite --seed {seed} --out {folder}`: "
        f"{len(members)} worlds, {SUITE_WORLDS_PER_CLASS} per clutter class (wall count "
        f"x wall length: {classes}); in each class the first world has the paper's "
        "starts and goal, the others four random starts and a random goal (at least "
        f"{MIN_DISTANCE:g} m apart). Every world is {VALID}; each line below remakes one "
        "world alone.\n\n"
        "| world | walls | wall length (m) | starts and goal | command |\n"
        "|---|---|---|---|---|\n")


def structured_suite(seed: int, per_kind: int | None, folder: str) -> tuple[list[Member], str]:
    """The structured suite of ``seed`` (per_kind worlds per kind and size; None: the
    default): its members, and its README above the rows."""
    from pcnav.sim import recipes

    def row(m) -> Callable:
        command = f"pcnav world recipe {m.command()} --out {m.name}.toml"
        return lambda world: (
            f"| {m.name} | {m.kind} | {world.arena[1] - world.arena[0]:.1f} x "
            f"{world.arena[3] - world.arena[2]:.1f} | {len(world.walls)} | {m.seed} "
            f"| `{command}` |")

    n = recipes.SUITE_PER_KIND if per_kind is None else per_kind
    members = [Member(m.name, m.generate, f"recipe {m.command()}", row(m))
               for m in recipes.structured_suite(seed, n)]
    flag = "" if per_kind is None else f" --per-kind {n}"
    kinds = "; ".join(f"`{kind}`: {text}" for kind, text in recipes.SUITE_KIND_NAMES.items())
    sizes = " and ".join(f"{2.2 * k:.1f} m x {3.0 * k:.1f} m" for k in recipes.SUITE_SCALES)
    return members, (
        f"# Structured world suite, seed {seed}\n\n"
        f"Made by `pcnav world suite --structured --seed {seed}{flag} --out {folder}`: "
        f"{len(members)} worlds, {n} per kind ({kinds}) and arena size ({sizes}, 4x the "
        f"area). World i (from 0) of kind and size g (from 0, in the table's order) has "
        f"recipe seed 1000 x {seed} + {recipes.MAX_PER_KIND} g + i, so suites of different "
        "seeds share no seed, and a suite of fewer worlds per kind holds the first worlds "
        f"of a larger one. Every world is {VALID} (every start reaches the goal); each "
        "line below remakes one world alone.\n\n"
        "| world | kind | arena (m) | walls | seed | command |\n"
        "|---|---|---|---|---|---|\n")
