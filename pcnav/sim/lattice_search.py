"""The planner's compiled kernels (pcnav.sim.planner): the simulator's action mask, an
octile-geodesic heuristic and a resumable A* over the merged 8-direction lattice.

The mask repeats :func:`pcnav.geometry.ray_distances` operation for operation (the same
floating-point results) on the wall edges a grid index keeps near the robot. The
heuristic is the shortest path from a node to the goal around the walls grown by the
footprint, measured in the octile norm, in which every lattice move is ``step`` long:
no lattice path can take fewer moves. Compiled with numba.
"""

from __future__ import annotations

import math

import numba
import numpy as np

SQRT2_1 = math.sqrt(2.0) - 1.0

FOUND, EXHAUSTED, LIMIT, PAUSED, FULL = 0, 1, 2, 3, 4
"""What :func:`search` returns: goal reached, lattice exhausted, node limit reached,
``pause`` expansions done (call again to go on), node arrays full (grow, call again)."""

KEY_ROW = 1 << 32
"""A merge key (kx, ky) is stored as kx * KEY_ROW + ky (int64)."""


@numba.njit(cache=True)
def octile(dx, dy):
    """Octile norm of (dx, dy) (m): the length of the fewest fractional moves along the
    8 headings that cover it."""
    ax, ay = abs(dx), abs(dy)
    return max(ax, ay) + SQRT2_1 * min(ax, ay)


@numba.njit(cache=True)
def mask_bits(x, y, rays, edges, cell_start, cell_list, grid, limits):
    """Bit j set iff action j is free at (x, y) (m): the simulator's rule,
    :func:`pcnav.geometry.free_distances` then ``action_mask``.

    rays (8R, 5): per ray, heading-major, its origin's offset from the robot (2), its
    unit direction (2) and its setback (m); edges (E, 4); cell_start, cell_list: CSR
    lists of the edges near each index cell; grid: (cx0, cy0, nx, ny), the index cells'
    first indices and counts (two beyond every edge's cell each way); limits: (cell side,
    max_range, step + clearance + tolerance).
    """
    reach, max_range, limit = limits[0], limits[1], limits[2]
    cx, cy = math.floor(x / reach) - grid[0], math.floor(y / reach) - grid[1]
    if not (0 <= cx < grid[2] and 0 <= cy < grid[3]):
        return 255  # beyond the index, farther than reach from every edge: all free
    c = cx * grid[3] + cy
    per_heading = rays.shape[0] // 8
    bits = 0
    for j in range(8):
        free = np.inf
        for r in range(j * per_heading, (j + 1) * per_heading):
            ox, oy = x + rays[r, 0], y + rays[r, 1]
            dx, dy = rays[r, 2], rays[r, 3]
            dist = max_range
            for k in range(cell_start[c], cell_start[c + 1]):
                e = cell_list[k]
                qx, qy = edges[e, 0], edges[e, 1]
                sx, sy = edges[e, 2] - qx, edges[e, 3] - qy
                wx, wy = qx - ox, qy - oy
                denom = dx * sy - dy * sx
                if abs(denom) > 1e-15:
                    s = (wx * sy - wy * sx) / denom
                    u = (wx * dy - wy * dx) / denom
                    if s >= 0.0 and u >= -1e-12 and u <= 1.0 + 1e-12 and s < dist:
                        dist = s
            free = min(free, dist + rays[r, 4])
        if free > limit:
            bits |= 1 << j
    return bits


@numba.njit(cache=True)
def _blocked(ax, ay, bx, by, verts, vstart, normals, offsets, boxes):
    """Whether segment a -> b passes through the interior of a grown wall (running along
    an edge or touching a corner is allowed), as :func:`pcnav.sim.planner._blocked`.

    verts (V, 2): the polygons' corners, polygon p from vstart[p] to vstart[p + 1];
    normals (V, 2), offsets (V,): edge k (corner k to the next) as n . x <= offset;
    boxes (P, 4): each polygon's bounding box xmin, ymin, xmax, ymax."""
    eps = 1e-9
    dx, dy = bx - ax, by - ay
    lox, hix = min(ax, bx), max(ax, bx)
    loy, hiy = min(ay, by), max(ay, by)
    for p in range(len(vstart) - 1):
        if (hix < boxes[p, 0] - eps or lox > boxes[p, 2] + eps
                or hiy < boxes[p, 1] - eps or loy > boxes[p, 3] + eps):
            continue
        first, last = vstart[p], vstart[p + 1]
        if last - first == 2:  # a segment: proper crossings only
            qx, qy = verts[first, 0], verts[first, 1]
            sx, sy = verts[first + 1, 0] - qx, verts[first + 1, 1] - qy
            d1 = dx * (qy - ay) - dy * (qx - ax)
            d2 = dx * (qy + sy - ay) - dy * (qx + sx - ax)
            d3 = sx * (ay - qy) - sy * (ax - qx)
            d4 = sx * (ay + dy - qy) - sy * (ax + dx - qx)
            if d1 * d2 < -1e-12 and d3 * d4 < -1e-12:
                return True
            continue
        t_lo, t_hi = 0.0, 1.0
        inside = True
        for k in range(first, last):
            num = offsets[k] - eps - (normals[k, 0] * ax + normals[k, 1] * ay)
            den = normals[k, 0] * dx + normals[k, 1] * dy
            if den > 0.0:
                t_hi = min(t_hi, num / den)
            elif den < 0.0:
                t_lo = max(t_lo, num / den)
            elif num <= 0.0:
                inside = False
                break
        if inside and t_hi - t_lo > 1e-12:
            return True
    return False


@numba.njit(cache=True)
def geodesic(x, y, bound, goal, corners, around, to_goal, verts, vstart, normals, offsets,
             boxes):
    """Octile length (m) of the shortest path from (x, y) to the goal around the grown
    walls: straight, or straight to a visible corner tangent there and on by the
    corners' shortest paths ``to_goal``; inf if there is none no longer than ``bound``
    (m; a parent's length plus its move bounds its child's, so few corners are sorted)."""
    if not _blocked(x, y, goal[0], goal[1], verts, vstart, normals, offsets, boxes):
        return octile(goal[0] - x, goal[1] - y)
    n = len(corners)
    keys, which = np.empty(n), np.empty(n, dtype=np.int64)
    m = 0
    for c in range(n):
        if not np.isfinite(to_goal[c]):
            continue
        ux, uy = corners[c, 0], corners[c, 1]
        dx, dy = x - ux, y - uy
        s0 = dx * (around[c, 0, 1] - uy) - dy * (around[c, 0, 0] - ux)
        s1 = dx * (around[c, 1, 1] - uy) - dy * (around[c, 1, 0] - ux)
        key = octile(dx, dy) + to_goal[c]
        if s0 * s1 >= -1e-18 and key <= bound:  # tangent at the corner, short enough
            keys[m], which[m] = key, c
            m += 1
    for k in np.argsort(keys[:m]):
        c = which[k]
        if not _blocked(x, y, corners[c, 0], corners[c, 1], verts, vstart, normals, offsets,
                        boxes):
            return keys[k]
    return np.inf


@numba.njit(cache=True)
def moves_to_goal(x, y, bound, heuristic, params):
    """(h, G): a lower bound h on the actions from (x, y) into the goal region, and the
    octile geodesic G (m) it comes from (params[4] = 1; ``bound`` as in
    :func:`geodesic`, inf: none) or inf (params[4] = 0, or no way round the grown walls):
    then h comes from the straight octile distance. The distance less params[5], over
    params[6] (m per action), rounded up."""
    goal = heuristic[0]
    d = np.inf
    if params[4] == 1.0:
        d = geodesic(x, y, bound, *heuristic)
        if not np.isfinite(d) and np.isfinite(bound):
            d = geodesic(x, y, np.inf, *heuristic)  # rounding broke the parent's bound
    far = d if np.isfinite(d) else octile(goal[0] - x, goal[1] - y)
    return max(0, math.ceil((far - params[5]) / params[6] - 1e-9)), d


@numba.njit(cache=True)
def _slot(table, key):
    """The slot of ``key`` in the open-addressing table (key, node) rows (size a power
    of 2; an empty slot's node is -1): where it is, or the empty slot it would take."""
    mask = len(table) - 1
    i = (key * -7046029254386353131) >> 20 & mask  # Fibonacci hashing
    while table[i, 1] >= 0 and table[i, 0] != key:
        i = (i + 1) & mask
    return i


@numba.njit(cache=True)
def rehash(table, size):
    """A table of ``size`` slots (a power of 2) holding ``table``'s entries."""
    out = np.full((size, 2), -1, dtype=np.int64)
    for row in range(len(table)):
        if table[row, 1] >= 0:
            out[_slot(out, table[row, 0])] = table[row]
    return out


@numba.njit(cache=True)
def _before(heap, a, b):
    """Whether heap entry a (f, -g, counter, node) comes before entry b."""
    for c in range(3):
        if heap[a, c] != heap[b, c]:
            return heap[a, c] < heap[b, c]
    return False


@numba.njit(cache=True)
def _push(heap, size, f, neg_g, counter, node):
    """Push an entry onto the binary heap of ``size`` entries; the new size."""
    heap[size, 0], heap[size, 1], heap[size, 2], heap[size, 3] = f, neg_g, counter, node
    i = size
    while i > 0 and _before(heap, i, (i - 1) // 2):
        p = (i - 1) // 2
        for c in range(4):
            heap[i, c], heap[p, c] = heap[p, c], heap[i, c]
        i = p
    return size + 1


@numba.njit(cache=True)
def _pop(heap, size):
    """Move the first entry of the binary heap to row ``size - 1``; the new size."""
    size -= 1
    for c in range(4):
        heap[0, c], heap[size, c] = heap[size, c], heap[0, c]
    i = 0
    while True:
        least, left = i, 2 * i + 1
        if left < size and _before(heap, left, least):
            least = left
        if left + 1 < size and _before(heap, left + 1, least):
            least = left + 1
        if least == i:
            return size
        for c in range(4):
            heap[i, c], heap[least, c] = heap[least, c], heap[i, c]
        i = least


@numba.njit(cache=True)
def search(pos, g, parent, closed, h, geo, table, heap, state, moves, mask, heuristic,
           params, max_nodes, pause):
    """A* over the lattice from node 0, resumable.

    One row per node: pos (m), g (actions from the start), parent, closed (expanded), h
    and geo (:func:`moves_to_goal`'s h and G). table: merge key -> node
    (:func:`_slot`); heap: (f, -g, counter, node) rows, ties broken toward the deeper
    node, then the earlier push.
    state: nodes stored, pushes, expansions, result node, heap size, f of the last
    node expanded (a lower bound on the actions to the goal). params: goal x, y
    (m), goal radius squared (m^2), merge grid (m), then :func:`moves_to_goal`'s. Moves
    reaching one merge cell are one node, which keeps the first position found. Returns
    FOUND (the goal node in state[3]), EXHAUSTED, LIMIT (more than ``max_nodes``
    expanded), PAUSED (``pause`` expansions done) or FULL (grow the rows, call again)."""
    n_nodes, counter, expanded, size = state[0], state[1], state[2], state[4]
    status = EXHAUSTED
    done = 0
    while size > 0:
        if n_nodes + 8 > len(g) or size + 8 > len(heap) or 2 * (n_nodes + 8) > len(table):
            status = FULL
            break
        if done >= pause:
            status = PAUSED
            break
        size = _pop(heap, size)
        i = heap[size, 3]
        if closed[i] or -heap[size, 1] != g[i]:
            continue  # a stale entry
        closed[i] = True
        state[5] = heap[size, 0]
        expanded += 1
        done += 1
        if expanded > max_nodes:
            status = LIMIT
            break
        x, y = pos[i, 0], pos[i, 1]
        dx, dy = x - params[0], y - params[1]
        if dx * dx + dy * dy < params[2]:
            state[3] = i
            status = FOUND
            break
        bits = mask_bits(x, y, *mask)
        ng = g[i] + 1
        for j in range(8):
            if not (bits >> j) & 1:
                continue
            nx, ny = x + moves[j, 0], y + moves[j, 1]
            key = np.int64(np.rint(nx / params[3])) * KEY_ROW + np.int64(np.rint(ny / params[3]))
            slot = _slot(table, key)
            k = table[slot, 1]
            if k >= 0:
                if g[k] <= ng:
                    continue
                closed[k] = False  # found shorter (a merged position): open again
            else:
                k = n_nodes
                n_nodes += 1
                table[slot, 0], table[slot, 1] = key, k
                pos[k, 0], pos[k, 1] = nx, ny
                closed[k] = False
                h[k], geo[k] = moves_to_goal(nx, ny, geo[i] + params[6] + 1e-9, heuristic,
                                             params)
            g[k] = ng
            parent[k] = i
            counter += 1
            size = _push(heap, size, ng + h[k], -ng, counter, k)
    state[0], state[1], state[2], state[4] = n_nodes, counter, expanded, size
    return status
