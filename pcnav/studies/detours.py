"""The path-matrix property (docs/model.md section 7, the paper's Fig. 4).

The robot walks two scripted paths in an open maze, each along the straight route
from a start to the goal with one detour that begins and ends at the same point of
the route: a loop, and an out-and-back deviation to the side. After each path,
every place cell's strongest outgoing connection is drawn; at the cell where the
detour begins it must still point along the optimal route, because walking a
detour out and back again cancels its own connections (Eq. 10 is antisymmetric in
the direction of travel) while the route onward is walked only forward.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from pcnav.config import STEP_SLACK, Config, footprint_of, world_file
from pcnav.core.path_matrix import PathMatrix
from pcnav.core.place_cells import PlaceCells
from pcnav.errors import ConfigError
from pcnav.experiment.folder import output_folder
from pcnav.experiment.records import write_run_config
from pcnav.files import atomic_path
from pcnav.report.plots import new_axes, save_figure
from pcnav.sim.world import World, load_world


@dataclass
class DetourResult:
    """One scripted path and what the path matrix learnt from it.

    positions: (P, 2) the walked positions (m); detour_xy: (2,) where the detour
    begins; cell: the place cell nearest to it; route_deg and connection_deg: the
    headings (degrees) of the route onward and of the cell's strongest connection;
    strongest: (N,) target of each cell's strongest connection (-1: none).
    """

    name: str
    positions: np.ndarray
    detour_xy: np.ndarray
    cell: int
    route_deg: float
    connection_deg: float
    error_deg: float
    holds: bool
    strongest: np.ndarray
    strength: np.ndarray


def walk(waypoints: np.ndarray, step: float) -> np.ndarray:
    """Positions every ``step`` metres of arc length along a polyline, ends included. (P, 2)."""
    waypoints = np.asarray(waypoints, dtype=float)
    legs = np.linalg.norm(np.diff(waypoints, axis=0), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(legs)])
    s = np.append(np.arange(0.0, arc[-1], step), arc[-1])
    return np.stack([np.interp(s, arc, waypoints[:, 0]), np.interp(s, arc, waypoints[:, 1])],
                    axis=1)


def scripted_paths(world: World, cfg: Config) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """The loop and the deviation paths: name -> (waypoints (W, 2), detour start (2,))."""
    d = cfg.detours
    start = np.asarray(world.starts[d.start - 1], dtype=float)
    goal = np.asarray(world.goal, dtype=float)
    u = (goal - start) / np.linalg.norm(goal - start)  # along the route
    n = np.array([-u[1], u[0]])  # to its left
    detour = start + d.detour_at * (goal - start)
    # The loop is a full circle to the left of the route, tangent to it at the detour point.
    centre = detour + d.loop_radius * n
    phase = np.linspace(0.0, 2 * np.pi, 64)
    circle = centre - d.loop_radius * (np.cos(phase)[:, None] * n - np.sin(phase)[:, None] * u)
    loop = np.vstack([start, circle, goal])
    deviation = np.vstack([start, detour, detour + d.deviation * n, detour, goal])
    return {"loop": (loop, detour), "deviation": (deviation, detour)}


def heading_deg(v: np.ndarray) -> float:
    return float(np.degrees(np.arctan2(v[1], v[0])))


def run_detours(cfg: Config, world: World, cells: PlaceCells | None = None) -> list[DetourResult]:
    """Walk each scripted path with a fresh path matrix and check the property (cells:
    the world's place cells, :meth:`PlaceCells.for_world` unless given)."""
    cells = cells or PlaceCells.for_world(cfg.place_cells, world, cfg.robot)
    return [measure_path(name, waypoints, detour, cells, world, cfg)
            for name, (waypoints, detour) in scripted_paths(world, cfg).items()]


def measure_path(name: str, waypoints: np.ndarray, detour: np.ndarray, cells: PlaceCells,
                 world: World, cfg: Config) -> DetourResult:
    """Walk one polyline into a fresh path matrix; compare the detour cell's strongest
    connection with the heading of the route onward, from ``detour`` to the goal."""
    positions = walk(waypoints, cfg.robot.step)
    path_matrix = PathMatrix(cells, world.segments(), max_step=cfg.robot.step * STEP_SLACK)
    path_matrix.update_along(cells, positions)
    strongest, strength = path_matrix.strongest_connections()
    cell = int(np.argmin(np.linalg.norm(cells.centres - detour, axis=1)))
    route_deg = heading_deg(np.asarray(world.goal) - detour)
    target = strongest[cell]
    connection_deg = (heading_deg(cells.centres[target] - cells.centres[cell])
                      if target >= 0 else float("nan"))
    error = abs((connection_deg - route_deg + 180.0) % 360.0 - 180.0)
    return DetourResult(name=name, positions=positions, detour_xy=detour, cell=cell,
                        route_deg=route_deg, connection_deg=connection_deg, error_deg=error,
                        holds=bool(target >= 0 and error <= cfg.detours.tolerance_deg),
                        strongest=strongest, strength=strength)


def detours_table(results: list[DetourResult]) -> str:
    """A markdown table of the property per path."""
    lines = ["| path | detour cell | route heading (deg) | strongest connection (deg) | "
             "difference (deg) | property holds |", "|---|---|---|---|---|---|"]
    for r in results:
        lines.append(f"| {r.name} | {r.cell} | {r.route_deg:.1f} | {r.connection_deg:.1f} | "
                     f"{r.error_deg:.1f} | {'yes' if r.holds else 'NO'} |")
    return "\n".join(lines) + "\n"


def plot_detour(result: DetourResult, cells: PlaceCells, world: World, *, fig=None, ax=None):
    """Strongest outgoing connection of every cell (arrows) over the walked path."""
    fig, ax = new_axes(fig, ax, size=(4.4, 6))
    x0, x1, y0, y1 = world.arena
    ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, lw=1.5, color="k"))
    for x_a, y_a, x_b, y_b in np.asarray(world.walls).reshape(-1, 4):
        ax.plot([x_a, x_b], [y_a, y_b], color="k", lw=2)
    ax.plot(*result.positions.T, color="tab:orange", lw=1, alpha=0.7, label="walked path")
    has = result.strongest >= 0
    origin = cells.centres[has]
    delta = cells.centres[result.strongest[has]] - origin
    ax.quiver(origin[:, 0], origin[:, 1], delta[:, 0], delta[:, 1], angles="xy",
              scale_units="xy", scale=1.6, width=0.004, color="tab:blue",
              label="strongest connection")
    c = cells.centres[result.cell]
    ax.plot(*c, "o", ms=9, mfc="none", mec="tab:red", mew=2, label="detour cell")
    ax.plot(*world.goal, "*", ms=14, color="tab:green", label="goal")
    ax.set_title(f"{result.name}: {result.error_deg:.0f} deg off the route "
                 f"({'holds' if result.holds else 'fails'})", fontsize=10)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal")
    ax.legend(loc="lower left", fontsize=7)
    return fig, ax


def run_detours_experiment(cfg: Config, out: Path) -> list[DetourResult]:
    """Run the Fig. 4 experiment on the first world; write detours.md and figures/detours.png,
    each whole or not at all."""
    if not cfg.protocol.worlds:
        raise ConfigError("protocol.worlds: the detours experiment needs one world")
    world = load_world(world_file(cfg.protocol.worlds[0]), defaults=cfg.world,
                       footprint=footprint_of(cfg.robot), step=cfg.robot.step)
    if not 1 <= cfg.detours.start <= len(world.starts):
        raise ConfigError(f"detours.start: {world.name} has starts 1-{len(world.starts)}, "
                          f"not {cfg.detours.start}")
    cells = PlaceCells.for_world(cfg.place_cells, world, cfg.robot)
    with output_folder(out):
        (out / "figures").mkdir(exist_ok=True)
        write_run_config(cfg, out)
        results = run_detours(cfg, world, cells)
        fig = Figure(figsize=(4.4 * len(results), 6), layout="constrained")
        FigureCanvasAgg(fig)
        for ax, result in zip(fig.subplots(1, len(results), squeeze=False)[0], results,
                              strict=True):
            plot_detour(result, cells, world, fig=fig, ax=ax)
        fig.suptitle("Strongest outgoing connection of each place cell after one scripted path")
        save_figure(fig, out / "figures" / "detours.png", dpi=120)
        with atomic_path(out / "detours.md") as tmp:
            tmp.write_text(f"# Path-matrix property on {world.name} (Fig. 4)\n\n"
                           + detours_table(results), encoding="utf-8")
    return results
