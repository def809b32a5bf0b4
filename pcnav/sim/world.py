"""Worlds: arena, wall segments, starts and goal (MODEL.md section 1)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class World:
    """One maze. Coordinates in metres.

    arena: xmin, xmax, ymin, ymax of the closed rectangle.
    walls: (K, 4) interior wall segments x1, y1, x2, y2 (the boundary is implied).
    starts: (S, 2) start positions, in the order episodes use them.
    goal: (2,) goal position; reached within ``goal_radius``.
    wall_thickness: thickness of every wall's box in the simulator.
    place_cells: optional place-cell layout (CSV path) that goes with the world.
    source: the file it was loaded from, if any.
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

    def boundary(self) -> np.ndarray:
        """(4, 4) the arena's four outer walls as segments."""
        x0, x1, y0, y1 = self.arena
        return np.array([[x0, y0, x1, y0], [x1, y0, x1, y1], [x1, y1, x0, y1], [x0, y1, x0, y0]])

    def segments(self) -> np.ndarray:
        """(4 + K, 4) every wall, boundary first."""
        return np.vstack([self.boundary(), np.asarray(self.walls, dtype=float).reshape(-1, 4)])
