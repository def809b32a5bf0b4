"""Worlds: arena, wall segments, starts and goal (docs/model.md section 1)."""

from __future__ import annotations

import json
import math
import os
import re
import reprlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from xml.etree import ElementTree

import numpy as np

from pcnav.config import RobotConfig, WorldConfig, footprint_of
from pcnav.errors import PcnavError, WorldError
from pcnav.files import atomic_path, check_input_file, tomllib
from pcnav.geometry import Footprint, wall_distances, wall_edges
from pcnav.sim.planner import SearchLimitError, min_actions


@dataclass(frozen=True, eq=False)
class World:
    """One maze. Coordinates in metres.

    arena: xmin, xmax, ymin, ymax of the closed rectangle.
    walls: (K, 4) interior wall segments x1, y1, x2, y2 (the boundary is implied):
        every wall in the scene, mapped or not.
    starts: (S, 2) start positions, in the order episodes use them.
    goal: (2,) goal position; reached within ``goal_radius``.
    wall_thickness: thickness of every wall's box in the simulator.
    place_cells: optional place-cell layout (CSV path) that goes with the world.
    source: the file it was loaded from, if any.
    mapped: (K,) bool, whether each interior wall is in the robot's map (None: all are);
        an unmapped wall (the world file's ``unmapped``) is in the scene, where the
        robot meets it, but neither the scan matcher nor the path matrix knows it.
    """

    name: str
    arena: tuple[float, float, float, float]
    walls: np.ndarray
    starts: np.ndarray
    goal: np.ndarray
    goal_radius: float
    wall_thickness: float
    place_cells: str | None = None
    source: str | None = None
    mapped: np.ndarray | None = None

    def boundary(self) -> np.ndarray:
        """(4, 4) the arena's four outer walls as segments."""
        x0, x1, y0, y1 = self.arena
        return np.array([[x0, y0, x1, y0], [x1, y0, x1, y1], [x1, y1, x0, y1], [x0, y1, x0, y0]])

    def segments(self) -> np.ndarray:
        """(4 + K, 4) every wall, boundary first."""
        return np.vstack([self.boundary(), np.asarray(self.walls, dtype=float).reshape(-1, 4)])

    def map_walls(self) -> np.ndarray:
        """(K', 4) the interior walls of the robot's map: those of the world file's
        ``walls``, without its ``unmapped`` ones."""
        walls = np.asarray(self.walls, dtype=float).reshape(-1, 4)
        return walls if self.mapped is None else walls[self.mapped]

    def map_segments(self) -> np.ndarray:
        """(4 + K', 4) every wall of the robot's map, boundary first."""
        return np.vstack([self.boundary(), self.map_walls()])

    def map_edges(self) -> np.ndarray:
        """The edges of the map's wall boxes, as :meth:`edges` but without unmapped walls."""
        return wall_edges(self.map_segments(), self.wall_thickness)

    def edges(self) -> np.ndarray:
        """(16 + 4K, 4) the edges of every wall's box, as the simulator and the mask see them."""
        return wall_edges(self.segments(), self.wall_thickness)

    def at_goal(self, xy: np.ndarray) -> bool:
        """Whether position xy (m) is in the goal region: within ``goal_radius`` of the goal."""
        d = np.asarray(xy, dtype=float) - self.goal
        return bool(d @ d < self.goal_radius**2)


BODY = RobotConfig(shape="body")
"""pcnav's own robot: the footprint worlds are validated for unless told otherwise."""

_TOML_KEYS = ("name", "arena", "goal", "goal_radius", "wall_thickness", "place_cells",
              "starts", "walls", "unmapped")


MAX_WALLS = 250
"""The most interior walls a world may have: the planner's shortest-path graph (the
corners of the walls grown by the robot) grows with the square of the walls, and 250
walls take it some seconds."""

NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._+-]{0,63}")
"""A world's name: it names files in a results folder and rows of its tables."""


def check_name(name: str, where: str = "name") -> None:
    """Refuse a world name that is not a plain file name (see ``NAME``)."""
    if not NAME.fullmatch(name):
        raise WorldError(f"{where} {reprlib.repr(name)}: a world name is 1-64 letters, digits, "
                         "'.', '_', '+' or '-', starting with a letter or digit")


def _number(value: Any, where: str, text: bool = False) -> float:
    """A coordinate: an integer or a float (TOML), or with ``text`` a string holding one
    (the authors' XML attributes)."""
    if isinstance(value, bool) or not isinstance(value, int | float | str) or (
            isinstance(value, str) and not text):
        raise WorldError(f"{where} must be a number, not {reprlib.repr(value)}")
    try:
        if isinstance(value, str) and "_" in value:  # float() reads "1_0" as 10
            raise ValueError(value)
        x = float(value)
    except (ValueError, OverflowError):
        raise WorldError(f"{where} must be a number of metres, not {reprlib.repr(value)}") from None
    if not (math.isfinite(x) and abs(x) <= 1e6):  # a size whose square overflows: no maze
        raise WorldError(f"{where} must be finite and within +-1e6 m, not "
                         f"{reprlib.repr(value)}")
    return x


def _check_wall_count(walls: Any) -> None:
    count = len(walls) if isinstance(walls, list) else 0
    if count > MAX_WALLS:
        raise WorldError(f"walls: {count} interior walls, more than the {MAX_WALLS} pcnav "
                         "plans over (its shortest-path graph grows with their square)")


def _row(value: Any, width: int, where: str) -> np.ndarray:
    """(width,) floats from a list of numbers, each checked."""
    if not isinstance(value, list) or len(value) != width:
        raise WorldError(f"{where} must be a list of {width} numbers, not {reprlib.repr(value)}")
    return np.array([_number(v, f"{where}[{k}]") for k, v in enumerate(value)])


def _rows(value: Any, width: int, where: str) -> np.ndarray:
    """(N, width) floats from a list of lists, each item checked."""
    if not isinstance(value, list):
        raise WorldError(f"{where} must be a list, not {type(value).__name__}")
    return np.array([_row(row, width, f"{where}[{i}]") for i, row in enumerate(value)]
                    ).reshape(len(value), width)


def _from_toml(path: Path, cfg: WorldConfig) -> World:
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as err:
        raise WorldError(f"not valid TOML ({err})") from None
    except RecursionError:
        raise WorldError("not a world: arrays or tables nested too deeply") from None
    unknown = sorted(set(data) - set(_TOML_KEYS))
    if unknown:
        raise WorldError(f"unknown key '{unknown[0]}' (known: {', '.join(_TOML_KEYS)})")
    for key in ("arena", "goal", "starts", "walls"):
        if key not in data:
            raise WorldError(f"missing '{key}'")
    _check_wall_count(data["walls"] + data.get("unmapped", []) if isinstance(
        data["walls"], list) and isinstance(data.get("unmapped", []), list) else data["walls"])
    arena = _row(data["arena"], 4, "arena")
    goal = _row(data["goal"], 2, "goal")
    name = data.get("name", path.stem)
    if not isinstance(name, str):
        raise WorldError(f"name must be a string, not {reprlib.repr(name)}")
    cells = data.get("place_cells")
    if cells is not None:
        if not isinstance(cells, str):
            raise WorldError(f"place_cells must be a string, not {reprlib.repr(cells)}")
        cells = str((path.parent / cells).resolve())
        try:
            check_input_file(cells, "place_cells")
        except PcnavError as err:
            raise WorldError(str(err)) from None
    walls = _rows(data["walls"], 4, "walls")
    unmapped = _rows(data.get("unmapped", []), 4, "unmapped")
    mapped = None
    if len(unmapped):
        mapped = np.arange(len(walls) + len(unmapped)) < len(walls)
        walls = np.vstack([walls, unmapped])
    return World(
        name=name, arena=tuple(arena), walls=walls, mapped=mapped,
        starts=_rows(data["starts"], 2, "starts"), goal=goal,
        goal_radius=_number(data.get("goal_radius", cfg.goal_radius), "goal_radius"),
        wall_thickness=_number(data.get("wall_thickness", cfg.wall_thickness),
                               "wall_thickness"),
        place_cells=cells, source=str(path))


def _from_xml(path: Path, cfg: WorldConfig) -> World:
    """The authors' maze: <wall x1 y1 x2 y2/> (the first four close the arena),
    <startPositions><pos x y w/></startPositions> (w, the heading, is not used) and
    <feeder x y/> (the goal). Goal radius and wall thickness come from ``cfg``."""
    try:
        root = ElementTree.parse(path).getroot()
    except ElementTree.ParseError as err:
        raise WorldError(f"not valid XML ({err})") from None

    def attrs(element, names, where):
        for n in names:
            if element.get(n) is None:
                raise WorldError(f"{where}: missing attribute '{n}'")
        return [_number(element.get(n), f"{where} attribute '{n}'", text=True) for n in names]

    _check_wall_count(list(root.iter("wall"))[4:])
    walls = np.array([attrs(e, ("x1", "y1", "x2", "y2"), f"wall {i + 1}")
                      for i, e in enumerate(root.iter("wall"))]).reshape(-1, 4)
    if len(walls) < 4:
        raise WorldError(f"needs the four arena walls first, found {len(walls)} walls")
    box = walls[:4]
    arena = (box[:, [0, 2]].min(), box[:, [0, 2]].max(), box[:, [1, 3]].min(),
             box[:, [1, 3]].max())
    sides = {tuple(sorted([tuple(w[:2]), tuple(w[2:])])) for w in box}
    expected = {tuple(sorted([tuple(s[:2]), tuple(s[2:])]))
                for s in World("", arena, np.empty((0, 4)), np.empty((0, 2)), np.zeros(2),
                               0.0, 0.0).boundary()}
    if sides != expected:
        raise WorldError("the first four walls do not close a rectangular arena")
    positions = [e for block in root.iter("startPositions") for e in block.iter("pos")]
    if len(positions) != len(list(root.iter("pos"))):
        raise WorldError("a <pos> outside <startPositions>: only those are starts")
    starts = np.array([attrs(e, ("x", "y"), f"start {i + 1}")
                       for i, e in enumerate(positions)]).reshape(-1, 2)
    feeders = list(root.iter("feeder"))
    if not feeders:
        raise WorldError("no goal (<feeder x y/>)")
    goal = np.array(attrs(feeders[0], ("x", "y"), "feeder"))
    return World(name=path.stem, arena=tuple(float(a) for a in arena), walls=walls[4:],
                 starts=starts, goal=goal, goal_radius=cfg.goal_radius,
                 wall_thickness=cfg.wall_thickness, source=str(path))


def validate(world: World, footprint: Footprint, step: float = RobotConfig.step, *,
             max_nodes: int = WorldConfig.planner_nodes, heuristic: str = "geodesic") -> None:
    """Raise WorldError (without the file prefix) unless the world can be used.

    Checks: arena, radius and thickness sane; every wall of non-zero length inside the
    arena; at least one start; every start and the goal inside the arena and at least the
    robot's clearance from every wall box; every start can reach the goal region (A*
    with that ``heuristic`` within ``max_nodes`` lattice nodes, pcnav.sim.planner).
    """
    x0, x1, y0, y1 = world.arena
    if not (x0 < x1 and y0 < y1):
        raise WorldError(f"arena [{', '.join(f'{v:g}' for v in world.arena)}] is empty "
                         "(need xmin < xmax, ymin < ymax)")
    if world.goal_radius <= 0:
        raise WorldError(f"goal_radius must be > 0, not {world.goal_radius!r}")
    if world.wall_thickness < 0:
        raise WorldError(f"wall_thickness must be >= 0, not {world.wall_thickness!r}")
    walls = np.asarray(world.walls, dtype=float).reshape(-1, 4)
    for i, w in enumerate(walls):
        if np.hypot(w[2] - w[0], w[3] - w[1]) <= 1e-9:
            raise WorldError(f"wall {i + 1} {w.tolist()} has zero length")
        if not (_inside(world, w[:2], 1e-9) and _inside(world, w[2:], 1e-9)):
            raise WorldError(f"wall {i + 1} {w.tolist()} leaves the arena")
    if len(world.starts) == 0:
        raise WorldError("no start")
    points = [(f"start {i + 1}", s) for i, s in enumerate(world.starts)] + [("goal", world.goal)]
    dist = wall_distances(np.array([p for _, p in points]), world.segments(),
                          world.wall_thickness)
    for (what, p), d in zip(points, dist, strict=True):
        if not _inside(world, p, 0.0):
            raise WorldError(f"{what} ({p[0]:g}, {p[1]:g}) lies outside the arena")
        if d < footprint.clearance - 1e-9:
            raise WorldError(f"{what} ({p[0]:g}, {p[1]:g}) lies {d:.3f} m from a wall, "
                             f"inside the robot's clearance of {footprint.clearance:g} m")
    for i, s in enumerate(world.starts):
        if world.at_goal(s):
            raise WorldError(f"start {i + 1} ({s[0]:g}, {s[1]:g}) lies within the goal radius "
                             f"({world.goal_radius:g} m): its episodes would have no action")
    if not step > 0:
        raise WorldError(f"the robot's step must be > 0 m, not {step!r}")
    for i, s in enumerate(world.starts):
        try:
            min_actions(world, s, footprint, step, max_nodes=max_nodes, heuristic=heuristic)
        except SearchLimitError as err:
            raise WorldError(f"start {i + 1} ({s[0]:g}, {s[1]:g}): {err.reason}") from None
        except WorldError:
            raise WorldError(f"start {i + 1} ({s[0]:g}, {s[1]:g}) cannot reach the goal "
                             f"for this robot") from None


def _inside(world: World, p: np.ndarray, tol: float) -> bool:
    x0, x1, y0, y1 = world.arena
    return bool(x0 - tol <= p[0] <= x1 + tol and y0 - tol <= p[1] <= y1 + tol)


def load_world(path: str | Path, *, defaults: WorldConfig | None = None,
               footprint: Footprint | None = None, step: float = RobotConfig.step) -> World:
    """Read a world file, pcnav TOML (``*.toml``) or the authors' XML (``*.xml``), and
    validate it for ``footprint`` (None: pcnav's body robot).

    ``defaults`` supplies what the file leaves out (goal radius, wall thickness).
    Any problem raises a one-line WorldError ``"<file>: <problem>"``.
    """
    path = Path(path)
    cfg = defaults or WorldConfig()
    footprint = footprint or footprint_of(BODY)
    try:
        if not path.is_file():
            raise WorldError("no such file")
        if path.suffix.lower() == ".xml":
            world = _from_xml(path, cfg)
        elif path.suffix.lower() == ".toml":
            world = _from_toml(path, cfg)
        else:
            raise WorldError("unknown world format (expected .toml or .xml)")
        check_name(world.name, "name" if path.suffix.lower() == ".toml" else "file name")
        validate(world, footprint, step, max_nodes=cfg.planner_nodes)
    except WorldError as err:
        raise WorldError(f"{path}: {err}") from None
    except (OSError, UnicodeDecodeError) as err:
        raise WorldError(f"{path}: cannot read ({err})") from None
    return world


def _fmt(x: float) -> str:
    return repr(float(x))


def to_toml(world: World, *, relative_to: Path | None = None, header: str = "") -> str:
    """The pcnav TOML text of ``world``; place_cells written relative to ``relative_to``."""
    lines = [f"# {line}" for line in header.splitlines()]
    lines += [f"name = {json.dumps(world.name)}",
              "arena = [" + ", ".join(map(_fmt, world.arena)) + "]  # xmin, xmax, ymin, ymax (m)",
              f"goal = [{_fmt(world.goal[0])}, {_fmt(world.goal[1])}]",
              f"goal_radius = {_fmt(world.goal_radius)}",
              f"wall_thickness = {_fmt(world.wall_thickness)}"]
    if world.place_cells is not None:
        cells = Path(world.place_cells)
        if relative_to is not None and cells.is_absolute():
            cells = Path(os.path.relpath(cells, relative_to))
        lines.append(f"place_cells = {json.dumps(cells.as_posix())}")
    lines.append("starts = [")
    lines += [f"  [{_fmt(x)}, {_fmt(y)}]," for x, y in world.starts]
    lines.append("]")
    lines.append("walls = [  # x1, y1, x2, y2 (m); the arena's four sides are implied")
    lines += ["  [" + ", ".join(map(_fmt, w)) + "]," for w in world.map_walls()]
    lines.append("]")
    if world.mapped is not None and not world.mapped.all():
        lines.append("unmapped = [  # walls in the scene that the robot's map lacks")
        lines += ["  [" + ", ".join(map(_fmt, w)) + "]," for w in
                  np.reshape(world.walls, (-1, 4))[~world.mapped]]
        lines.append("]")
    return "\n".join(lines) + "\n"


def save_world(world: World, path: str | Path, *, header: str = "") -> None:
    """Write ``world`` as pcnav TOML, atomically (a temporary file renamed into place)."""
    path = Path(path)
    text = to_toml(world, relative_to=path.resolve().parent, header=header)
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
