"""The authors' maze XML, written by the tests themselves, and the folder of the authors'
own files.

The tests of the XML format use files this module writes in that format (the shipped
worlds, or any World, as the authors' simulator lays them out). The tests that compare
pcnav with the authors' own files read them from the folder named by the environment
variable PCNAV_REFERENCE (open.xml, M104.xml, M204.xml, M100.xml, M200.xml, u16_20.csv)
and skip without it: the repository names no folder outside itself.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from pcnav.sim.world import World, load_world

REFERENCE_ENV = "PCNAV_REFERENCE"
REFERENCE = Path(os.environ[REFERENCE_ENV]) if os.environ.get(REFERENCE_ENV) else None
"""The folder of the authors' own files, or None."""

needs_reference = pytest.mark.skipif(
    REFERENCE is None or not REFERENCE.is_dir(),
    reason=f"compares with the authors' own files: set {REFERENCE_ENV} to their folder")

SHIPPED = Path(__file__).resolve().parents[1] / "worlds"
"""The repository's worlds/ (M000, M104 and M204 as pcnav TOML)."""


def to_authors_xml(world: World) -> str:
    """``world`` in the authors' format: the arena's four sides first, then the interior
    walls, the starts in <startPositions> and the goal as the feeder."""
    x0, x1, y0, y1 = world.arena
    sides = [(x0, y0, x0, y1), (x0, y1, x1, y1), (x1, y0, x1, y1), (x0, y0, x1, y0)]
    walls = [*sides, *(tuple(w) for w in world.walls)]
    lines = ['<?xml version="1.0" encoding="us-ascii"?>', "", "<world>", ""]
    lines += [f'    <wall x1="{a!r}" y1="{b!r}" x2="{c!r}" y2="{d!r}" />'
              for a, b, c, d in (map(float, w) for w in walls)]
    lines += ["", "    <startPositions>"]
    lines += [f'        <pos x="{float(x)!r}" y="{float(y)!r}" w="0.0" />' for x, y in world.starts]
    lines += ["    </startPositions>", "",
              f'    <feeder id="1" x="{float(world.goal[0])!r}" y="{float(world.goal[1])!r}" />',
              "", "</world>", ""]
    return "\n".join(lines)


def shipped_as_xml(folder: Path, name: str) -> Path:
    """The shipped world ``name`` (M000, M104, M204) written as ``folder/name.xml``."""
    path = Path(folder) / f"{name}.xml"
    path.write_text(to_authors_xml(load_world(SHIPPED / f"{name}.toml")), encoding="ascii")
    return path
