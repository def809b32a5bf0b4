"""Plane geometry shared by the learning core and the simulator (pure numpy).

Walls are segments, arrays of shape (K, 4) holding x1, y1, x2, y2 in metres.
In the simulator each wall is a box of thickness ``t`` centred on its segment; the
pure-geometry ray casts below see the same rectangle, so that the ray-cast action
mask, the planner and the tests all apply one rule.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

HEADINGS = np.arange(8) * (np.pi / 4)
"""(8,) headings of the allocentric actions j = 0..7, radians (0 = +x, counter-clockwise)."""

MASK_TOLERANCE = 1e-9
"""Free distances within this of the limit count as blocked (1.1 - 1.0 != 0.1 in floats)."""


def _cross(ax, ay, bx, by):
    return ax * by - ay * bx


def crosses_any_wall(a: np.ndarray, b: np.ndarray, walls: np.ndarray) -> np.ndarray:
    """Whether each segment a[m] -> b[m] properly crosses at least one wall.

    a, b: (M, 2) endpoints; walls: (K, 4). A proper crossing is one where each
    segment has the other's endpoints strictly on opposite sides; touching an end
    point or running along a wall does not count. Returns (M,) bool.
    """
    a = np.asarray(a, dtype=float).reshape(-1, 2)
    b = np.asarray(b, dtype=float).reshape(-1, 2)
    walls = np.asarray(walls, dtype=float).reshape(-1, 4)
    if len(walls) == 0 or len(a) == 0:
        return np.zeros(len(a), dtype=bool)
    px, py = a[:, None, 0], a[:, None, 1]
    rx, ry = b[:, None, 0] - px, b[:, None, 1] - py
    qx, qy = walls[None, :, 0], walls[None, :, 1]
    sx, sy = walls[None, :, 2] - qx, walls[None, :, 3] - qy
    # Orientation of each wall end w.r.t. segment ab, and of each segment end w.r.t. the wall.
    d1 = _cross(rx, ry, qx - px, qy - py)
    d2 = _cross(rx, ry, qx + sx - px, qy + sy - py)
    d3 = _cross(sx, sy, px - qx, py - qy)
    d4 = _cross(sx, sy, px + rx - qx, py + ry - qy)
    eps = 1e-12
    proper = (d1 * d2 < -eps) & (d3 * d4 < -eps)
    return proper.any(axis=1)


def wall_edges(walls: np.ndarray, thickness: float) -> np.ndarray:
    """The four edges of each wall's box footprint, shape (4K, 4).

    Each wall is a rectangle as long as its segment and ``thickness`` wide,
    centred on the segment. With thickness 0 the edges collapse onto the segment.
    """
    walls = np.asarray(walls, dtype=float).reshape(-1, 4)
    p, q = walls[:, :2], walls[:, 2:]
    d = q - p
    length = np.linalg.norm(d, axis=1, keepdims=True)
    n = np.stack([-d[:, 1], d[:, 0]], axis=1) / np.where(length > 0, length, 1.0)
    h = 0.5 * thickness * n
    c = [p + h, q + h, q - h, p - h]  # corners, in order round the rectangle
    edges = [np.hstack([c[i], c[(i + 1) % 4]]) for i in range(4)]
    return np.vstack(edges)


def ray_distances(origins: np.ndarray, directions: np.ndarray, edges: np.ndarray,
                  max_range: float) -> np.ndarray:
    """Distance along each ray to the first edge it meets, capped at ``max_range``.

    origins, directions: (R, 2), directions of unit length; edges: (E, 4) segments
    (for instance from :func:`wall_edges`). Returns (R,) metres.
    """
    o = np.asarray(origins, dtype=float).reshape(-1, 2)
    d = np.asarray(directions, dtype=float).reshape(-1, 2)
    edges = np.asarray(edges, dtype=float).reshape(-1, 4)
    out = np.full(len(o), float(max_range))
    if len(edges) == 0:
        return out
    qx, qy = edges[None, :, 0], edges[None, :, 1]
    sx, sy = edges[None, :, 2] - qx, edges[None, :, 3] - qy
    dx, dy = d[:, None, 0], d[:, None, 1]
    wx, wy = qx - o[:, None, 0], qy - o[:, None, 1]
    denom = _cross(dx, dy, sx, sy)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = _cross(wx, wy, sx, sy) / denom  # distance along the ray
        u = _cross(wx, wy, dx, dy) / denom  # position along the edge, 0..1
    hit = (np.abs(denom) > 1e-15) & (s >= 0.0) & (u >= -1e-12) & (u <= 1.0 + 1e-12)
    s = np.where(hit, s, np.inf).min(axis=1)
    return np.minimum(out, s)


@dataclass(frozen=True)
class Footprint:
    """What the action mask checks for one robot: a disc swept along each heading.

    radius: radius of the disc (m), 0 for a point; parallel rays cover its width.
    clearance: free distance required beyond the step, at the disc's centre line (m).
    rays: number of parallel rays per heading, evenly spread over [-radius, radius].
    (A robot's: pcnav.config.footprint_of.)

    The disc's front edge at lateral offset s lies sqrt(radius^2 - s^2) ahead of its
    centre, so a ray at offset s needs clearance - radius + sqrt(radius^2 - s^2) (not
    the full clearance) beyond the step: the mask then checks exactly the area the disc
    sweeps, pushed clearance - radius ahead. With clearance = radius a move that was
    free is always free to undo (it sweeps the same capsule), so the robot can never
    walk into a pocket it cannot leave; with a narrower disc it can, and then takes the
    move with the most room (pcnav.sim.simulator).
    """

    radius: float
    clearance: float
    rays: int = 5

    def offsets(self) -> np.ndarray:
        """(R,) lateral offsets of the rays from the robot's centre line (m)."""
        if self.radius == 0.0:
            return np.zeros(1)
        return np.linspace(-self.radius, self.radius, self.rays)

    def setbacks(self) -> np.ndarray:
        """(R,) radius - sqrt(radius^2 - s^2) per ray: added to each ray's free distance."""
        off = self.offsets()
        return self.radius - np.sqrt(np.maximum(self.radius**2 - off**2, 0.0))

    def rays_at(self, xy: np.ndarray, offset: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """Origins and unit directions (8R, 2) of the rays at position ``xy``, heading-major.

        offset: the rays of heading j point along theta_j + offset (rad).
        """
        off = self.offsets()
        headings = HEADINGS + offset
        u = np.stack([np.cos(headings), np.sin(headings)], axis=1)  # (8, 2)
        n = np.stack([-u[:, 1], u[:, 0]], axis=1)
        origins = np.asarray(xy, dtype=float)[None, None, :] + off[None, :, None] * n[:, None, :]
        directions = np.broadcast_to(u[:, None, :], origins.shape)
        return origins.reshape(-1, 2), directions.reshape(-1, 2).copy()


def free_distances(xy: np.ndarray, edges: np.ndarray, footprint: Footprint,
                   max_range: float, offset: float = 0.0) -> np.ndarray:
    """(8,) how far the footprint's disc can move along each heading, plus its clearance.

    The shortest over its rays of (ray distance + the ray's setback), in metres; compare
    with step + clearance (:func:`action_mask`). offset: headings turned by it (rad).
    """
    origins, directions = footprint.rays_at(xy, offset)
    dist = ray_distances(origins, directions, edges, max_range)
    return (dist.reshape(8, -1) + footprint.setbacks()).min(axis=1)


def action_mask(free: np.ndarray, step: float, clearance: float) -> np.ndarray:
    """(8,) bool: action j is free iff free[j] exceeds step + clearance (tolerance 1e-9)."""
    return np.asarray(free) > step + clearance + MASK_TOLERANCE


def point_segment_distances(points: np.ndarray, segments: np.ndarray) -> np.ndarray:
    """(P, K) distance from each point to each segment (m); points (P, 2), segments (K, 4)."""
    p = np.asarray(points, dtype=float).reshape(-1, 2)[:, None, :]
    s = np.asarray(segments, dtype=float).reshape(-1, 4)[None, :, :]
    a, d = s[..., :2], s[..., 2:] - s[..., :2]
    dd = (d * d).sum(axis=-1)
    t = np.clip(((p - a) * d).sum(axis=-1) / np.where(dd > 0, dd, 1.0), 0.0, 1.0)
    return np.linalg.norm(p - (a + t[..., None] * d), axis=-1)


def segment_distances(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(A, B) shortest distance between each segment of ``a`` (A, 4) and of ``b`` (B, 4) (m).

    Zero where two segments cross or touch; otherwise the minimum over the four
    end-point-to-segment distances, which is exact for non-crossing segments.
    """
    a = np.asarray(a, dtype=float).reshape(-1, 4)
    b = np.asarray(b, dtype=float).reshape(-1, 4)
    d = np.minimum.reduce([
        point_segment_distances(a[:, :2], b), point_segment_distances(a[:, 2:], b),
        point_segment_distances(b[:, :2], a).T, point_segment_distances(b[:, 2:], a).T])
    crossing = np.array([crosses_any_wall(a[:, :2], a[:, 2:], w[None]) for w in b]).T
    return np.where(crossing.reshape(d.shape), 0.0, d)


def wall_distances(points: np.ndarray, walls: np.ndarray, thickness: float) -> np.ndarray:
    """(P,) distance from each point to the nearest wall box, 0 inside one (m).

    walls (K, 4) are the segments; each box is ``thickness`` wide, centred on its
    segment, as in :func:`wall_edges`.
    """
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    walls = np.asarray(walls, dtype=float).reshape(-1, 4)
    if len(walls) == 0:
        return np.full(len(points), np.inf)
    edges = wall_edges(walls, thickness).reshape(4, -1, 4)
    outside = np.min([point_segment_distances(points, e) for e in edges], axis=0)  # (P, K)
    a, d = walls[None, :, :2], walls[None, :, 2:] - walls[None, :, :2]
    length = np.linalg.norm(d, axis=-1)
    u = d / np.where(length > 0, length, 1.0)[..., None]
    r = points[:, None, :] - a
    along = (r * u).sum(axis=-1)
    across = np.abs(r[..., 0] * u[..., 1] - r[..., 1] * u[..., 0])
    inside = (along >= 0) & (along <= length) & (across <= 0.5 * thickness)
    return np.where(inside, 0.0, outside).min(axis=1)


def _closest_points(p: np.ndarray, s: np.ndarray) -> np.ndarray:
    """(P, 2) the point of segment s (P, 4) nearest to point p (P, 2), pair by pair."""
    a, d = s[:, :2], s[:, 2:] - s[:, :2]
    dd = (d * d).sum(axis=1)
    t = np.clip(((p - a) * d).sum(axis=1) / np.where(dd > 0, dd, 1.0), 0.0, 1.0)
    return a + t[:, None] * d


def narrow_gaps(walls: np.ndarray, thickness: float, width: float) -> np.ndarray:
    """(G, 4) segments that close every gap narrower than ``width`` (m) between two walls.

    walls (K, 4): segments, each a box ``thickness`` wide. A gap is the space between two
    walls whose boxes lie 0 < w < width apart (walls that touch or cross leave none); its
    segment joins their nearest points. A wall, the segment and the other wall form one
    connected barrier, so nothing passes between the two walls there.
    """
    walls = np.asarray(walls, dtype=float).reshape(-1, 4)
    i, j = np.triu_indices(len(walls), k=1)
    apart = segment_distances(walls, walls)[i, j] - thickness
    narrow = (apart > 0) & (apart < width)
    i, j = i[narrow], j[narrow]
    a, b = walls[i], walls[j]
    candidates = [(a[:, :2], _closest_points(a[:, :2], b)),
                  (a[:, 2:], _closest_points(a[:, 2:], b)),
                  (_closest_points(b[:, :2], a), b[:, :2]),
                  (_closest_points(b[:, 2:], a), b[:, 2:])]
    lengths = np.array([np.linalg.norm(p - q, axis=1) for p, q in candidates])  # (4, G)
    best, rows = lengths.argmin(axis=0), np.arange(len(i))
    p = np.stack([c[0] for c in candidates])[best, rows]
    q = np.stack([c[1] for c in candidates])[best, rows]
    return np.hstack([p, q]).reshape(-1, 4)
