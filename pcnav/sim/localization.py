"""Localization: the robot's 2D range scanner, and the scan matcher that corrects its
odometry once per action ([robot] localization = 'scan_match'; docs/model.md
section 8.6).

The scanner is physical: :class:`RangeScanner` casts its beams in one ``rayTestBatch``
from the scanner's TRUE pose (the URDF's ``scanner`` sensor frame on the body) and
returns ranges only, with Gaussian range noise and dropped beams drawn from a
generator of its own. The estimator is not: :class:`ScanMatcher` receives those
body-frame ranges, the odometric prediction and the map (the world file's walls, not
the scene's), and nothing else, so no decision of the robot reads the true pose.

A match is gated on its quality: the share of returns lying within
``inlier_distance`` of a mapped wall and their RMS distance. A refused match is tried
again from turned headings (an in-place turn can slip by tens of degrees); if none is
accepted the prediction is kept, and the refusal counted. An accepted correction moves
the believed position at most ``max_correction`` per action.
"""

from __future__ import annotations

import math

import numpy as np

from pcnav.config import ScanMatchConfig, ScannerConfig
from pcnav.errors import ConfigError
from pcnav.sim.scan_match import COARSE, EdgeGrid, Match
from pcnav.sim.scene import WALL_GROUP, BulletClient
from pcnav.sim.world import World

HEADING_STEP = 10.0
"""The retries of a refused match turn the predicted heading in steps of this (degrees)."""
MIN_SCAN_STD = 0.002
"""The scan's std in the prior's weight is at least this (m): a noiseless scanner does
not make the prior weightless."""


def beam_angles(scanner: ScannerConfig) -> np.ndarray:
    """(beams,) beam directions in the scanner frame (rad), evenly over the field of
    view centred ahead; a full circle does not repeat its first beam."""
    fov = math.radians(scanner.field_of_view)
    if scanner.field_of_view >= 360.0:
        return -math.pi + fov * np.arange(scanner.beams) / scanner.beams
    return -0.5 * fov + fov * np.arange(scanner.beams) / max(scanner.beams - 1, 1)


class RangeScanner:
    """The beams of a 2D scanner mounted at ``mount`` (body frame, m) whose base frame is
    ``base_height`` above the floor: one ``rayTestBatch`` per scan, seeing the walls."""

    def __init__(self, client: BulletClient, scanner: ScannerConfig,
                 mount: tuple[float, float, float], base_height: float):
        self.cfg = scanner
        self.mount = np.array(mount[:2])
        self.height = base_height + mount[2]
        self.angles = beam_angles(scanner)
        self.directions = np.stack([np.cos(self.angles), np.sin(self.angles)], axis=1)
        self._cast = client.rayTestBatch

    def scan(self, true_pose: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """(beams,) ranges (m) from the scanner at the body's TRUE pose (x, y, heading),
        NaN where a beam met no wall within max_range or was dropped."""
        x, y, heading = (float(v) for v in true_pose)
        cos, sin = math.cos(heading), math.sin(heading)
        turn = np.array([[cos, sin], [-sin, cos]])
        origin = np.array([x, y]) + self.mount @ turn
        ends = origin + self.cfg.max_range * (self.directions @ turn)
        z = np.full((len(ends), 1), self.height)
        starts = np.hstack([np.broadcast_to(origin, ends.shape), z])
        hits = self._cast(starts.tolist(), np.hstack([ends, z]).tolist(),
                          collisionFilterMask=WALL_GROUP)
        ranges = np.array([h[2] if h[0] >= 0 else math.nan for h in hits]) * self.cfg.max_range
        noise = rng.standard_normal(len(ranges)) * self.cfg.range_noise
        dropped = rng.random(len(ranges)) < self.cfg.dropout
        ranges = ranges + noise
        ranges[dropped | (ranges <= 0.0)] = math.nan
        return ranges


class ScanMatcher:
    """Pose estimates from body-frame scans against a map: :meth:`estimate`.

    match: the matcher's and gate's settings; scanner: the beams' geometry and noise
    (the prior's weight); mount: the scanner frame on the body (m). Counts
    ``accepted`` and ``rejected`` matches since it was made.
    """

    def __init__(self, match: ScanMatchConfig, scanner: ScannerConfig,
                 mount: tuple[float, float, float]):
        self.cfg = match
        self.mount = np.array(mount[:2])
        angles = beam_angles(scanner)
        self.directions = np.stack([np.cos(angles), np.sin(angles)], axis=1)
        scan_std = max(scanner.range_noise, MIN_SCAN_STD)
        self.prior_weight_xy = (scan_std / match.prior_position) ** 2
        self.prior_weight_heading = (scan_std / match.prior_heading) ** 2
        self.map: EdgeGrid | None = None
        self.accepted = self.rejected = 0

    def load_map(self, world: World) -> None:
        """Match against ``world``'s mapped walls (the world file's, boundary included)."""
        self.map = EdgeGrid(world.map_edges(), world.arena, COARSE * self.cfg.inlier_distance)

    def estimate(self, ranges: np.ndarray, prior: np.ndarray) -> Match:
        """Match a scan (beams,) of ranges (m, NaN: no return) from the odometric
        prediction ``prior`` (3,) x, y, heading. A match the gate refuses is tried again
        from headings turned by +-HEADING_STEP, +-2 HEADING_STEP, ... up to
        ``heading_search``, nearest first, until one is accepted; its position is taken
        at most ``max_correction`` from the prior. With none accepted, the prior is kept
        (the match returned is the first one, refused)."""
        cfg, valid = self.cfg, np.isfinite(ranges)
        points = self.mount + ranges[valid, None] * self.directions[valid]
        prior = np.asarray(prior, dtype=float)
        if len(points) == 0:
            self.rejected += 1
            return Match(prior, 0.0, math.inf, False)
        first = best = self._match(points, prior)
        turns = np.radians(np.arange(HEADING_STEP, cfg.heading_search + 1e-9, HEADING_STEP))
        for turn in (sign * t for t in turns for sign in (1.0, -1.0)):
            if best.accepted:
                break
            best = self._match(points, prior + np.array([0.0, 0.0, turn]))
        if not best.accepted:
            self.rejected += 1
            return Match(prior, first.inlier_share, first.residual, False)
        self.accepted += 1
        shift = best.pose[:2] - prior[:2]
        distance = math.hypot(*shift)
        if distance <= cfg.max_correction:
            return best
        xy = prior[:2] + shift * (cfg.max_correction / distance)
        return Match(np.array([xy[0], xy[1], best.pose[2]]), best.inlier_share, best.residual,
                     True)

    def _match(self, points: np.ndarray, start: np.ndarray) -> Match:
        """One gated match of body-frame ``points`` (N, 2) from the pose ``start``."""
        cfg = self.cfg
        pose, inliers, residual = self.map.match(
            points, start, iterations=cfg.iterations, inlier_distance=cfg.inlier_distance,
            prior_weight_xy=self.prior_weight_xy, prior_weight_heading=self.prior_weight_heading)
        share = inliers / len(points)
        return Match(pose, share, residual,
                     share >= cfg.min_inlier_share and residual <= cfg.max_residual)


def check_scanner_range(world: World, scanner: ScannerConfig, source: str = "",
                        resolution: float = 0.02) -> None:
    """Refuse a max_range that leaves some of ``world`` out of sight of every wall: it
    must exceed the arena's largest clearance (the radius of the largest disc free of
    walls, on a grid of ``resolution``, m), or the scanner sees nothing there. source:
    the error's prefix (the config file)."""
    from scipy.ndimage import distance_transform_edt

    x0, x1, y0, y1 = world.arena
    columns, rows = (max(2, math.ceil(span / resolution) + 1) for span in (x1 - x0, y1 - y0))
    occupied = np.zeros((rows, columns), dtype=bool)
    for ax, ay, bx, by in world.segments():
        samples = max(2, math.ceil(math.hypot(bx - ax, by - ay) / (0.5 * resolution)) + 1)
        t = np.linspace(0.0, 1.0, samples)
        c = np.clip(np.round((ax + t * (bx - ax) - x0) / resolution).astype(int), 0, columns - 1)
        r = np.clip(np.round((ay + t * (by - ay) - y0) / resolution).astype(int), 0, rows - 1)
        occupied[r, c] = True
    clearance = float(distance_transform_edt(~occupied).max()) * resolution
    if scanner.max_range <= clearance + resolution:
        raise ConfigError(f"{source}scanner.max_range: {scanner.max_range:g} m does not reach "
                          f"a wall from everywhere in {world.name} (its largest clearance is "
                          f"{clearance:.2f} m): set it above {clearance + resolution:.2f}")
