"""Localization: what a scan match costs and how close it lands, and what a wrong map does.

Usage: python benchmarks/localization.py [--json] [--actions N]

1. **Matchers on the same scans.** The dynamic body robot takes N random free actions
   on M204; at each stop its scanner's scan (180 beams, 1 cm noise) is matched from a
   prior drawn around the true pose (1 cm, 1 cm, 0.03 rad std), by pcnav's matcher and,
   if the package is installed (``pip install small_gicp``), by small_gicp's ICP and
   GICP (the 2D scan and the map's wall faces extruded to three z-layers 1 cm apart,
   both sampled every 5 mm, correspondences within 0.2 m). Reported: ms per match
   (process CPU time) and the position error, median and largest (mm).
2. **A wrong map.** N random free actions at 2 % wheel slip and encoder noise with
   localization = 'scan_match' on M204 and on M204-box (M204 with an unmapped 0.3 m box,
   worlds/localization/), from beside the box: the pose error (median and largest, mm),
   the inlier share (smallest and median) and the matches the gate refused.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

from pcnav.config import RobotConfig
from pcnav.sim.simulator import Simulator
from pcnav.sim.world import load_world

REPO = Path(__file__).resolve().parents[1]
SCANNING = RobotConfig(motion="dynamic", shape="body", localization="scan_match")


def scans(world, actions: int, rng) -> tuple[Simulator, list[np.ndarray], list[np.ndarray]]:
    """A scanning simulator and the true poses and scans of ``actions`` random stops."""
    sim = Simulator(world, SCANNING)
    sim.reset(world.starts[0], scan_rng=np.random.default_rng(0))
    poses, ranges = [], []
    for _ in range(actions):
        free = np.flatnonzero(sim.action_mask())
        sim.step(int(free[rng.integers(len(free))]))
        poses.append(sim.true_pose())
        ranges.append(sim.scanner.scan(poses[-1], rng))
    return sim, poses, ranges


def small_gicp_matcher(world, mount: np.ndarray, directions: np.ndarray):
    """A match function by small_gicp (None when it is not installed)."""
    try:
        import small_gicp
    except ImportError:
        return None
    layers = (-0.01, 0.0, 0.01)
    faces = []
    for x1, y1, x2, y2 in world.map_edges():
        t = np.linspace(0.0, 1.0, max(2, int(math.hypot(x2 - x1, y2 - y1) / 0.005) + 1))
        faces += [np.stack([x1 + t * (x2 - x1), y1 + t * (y2 - y1), np.full(len(t), z)], 1)
                  for z in layers]
    target, tree = small_gicp.preprocess_points(np.vstack(faces), downsampling_resolution=0.005,
                                                num_neighbors=10)

    def match(kind: str, ranges: np.ndarray, prior: np.ndarray) -> np.ndarray:
        valid = np.isfinite(ranges)
        body = mount + ranges[valid, None] * directions[valid]
        source = np.vstack([np.hstack([body, np.full((len(body), 1), z)]) for z in layers])
        cloud, _ = small_gicp.preprocess_points(source, downsampling_resolution=0.005,
                                                num_neighbors=10)
        cos, sin = math.cos(prior[2]), math.sin(prior[2])
        init = np.eye(4)
        init[:2, :2] = [[cos, -sin], [sin, cos]]
        init[:2, 3] = prior[:2]
        result = small_gicp.align(target, cloud, tree, init_T_target_source=init,
                                  registration_type=kind, max_correspondence_distance=0.2)
        return result.T_target_source[:2, 3]

    return match


def compare_matchers(actions: int) -> dict[str, float]:
    world = load_world(REPO / "worlds" / "M204.toml")
    rng = np.random.default_rng(1)
    sim, poses, ranges = scans(world, actions, rng)
    priors = [p + rng.normal(0.0, [0.01, 0.01, 0.03]) for p in poses]
    matchers = {"pcnav": lambda r, prior: sim.matcher.estimate(r, prior).pose[:2]}
    gicp = small_gicp_matcher(world, sim.matcher.mount, sim.matcher.directions)
    if gicp is not None:
        matchers["small_gicp_icp"] = lambda r, prior: gicp("ICP", r, prior)
        matchers["small_gicp_gicp"] = lambda r, prior: gicp("GICP", r, prior)
    result = {}
    for name, match in matchers.items():
        t0 = time.process_time()
        found = [match(r, prior) for r, prior in zip(ranges, priors, strict=True)]
        seconds = time.process_time() - t0
        errors = [math.dist(f, p[:2]) for f, p in zip(found, poses, strict=True)]
        result[f"{name}_ms_per_match"] = 1000.0 * seconds / actions
        result[f"{name}_median_error_mm"] = 1000.0 * float(np.median(errors))
        result[f"{name}_max_error_mm"] = 1000.0 * max(errors)
    sim.close()
    return result


def wrong_map(actions: int) -> dict[str, float]:
    result = {}
    robot = RobotConfig(motion="dynamic", shape="body", localization="scan_match",
                        wheel_slip=0.02, encoder_noise=0.02)
    for name, path in (("M204", REPO / "worlds" / "M204.toml"),
                       ("M204_box", REPO / "worlds" / "localization" / "M204-box.toml")):
        rng = np.random.default_rng(3)
        with Simulator(load_world(path), robot) as sim:
            sim.reset((0.7, -0.6), rng=np.random.default_rng(1),
                      scan_rng=np.random.default_rng(2))
            errors, shares = [], []
            for _ in range(actions):
                free = np.flatnonzero(sim.action_mask())
                sim.step(int(free[rng.integers(len(free))]))
                errors.append(math.dist(sim.pose()[:2], sim.true_pose()[:2]))
                shares.append(sim.last_match.inlier_share)
            result[f"{name}_median_pose_error_mm"] = 1000.0 * float(np.median(errors))
            result[f"{name}_max_pose_error_mm"] = 1000.0 * max(errors)
            result[f"{name}_min_inlier_share"] = min(shares)
            result[f"{name}_median_inlier_share"] = float(np.median(shares))
            result[f"{name}_rejected_matches"] = sim.rejected_matches
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="last line: one JSON object")
    parser.add_argument("--actions", type=int, default=300, help="random actions per part")
    args = parser.parse_args()
    result = {**compare_matchers(args.actions), **wrong_map(args.actions)}
    for key, value in result.items():
        print(f"{key:40s} {value:10.3f}")
    if args.json:
        print(json.dumps({k: round(v, 4) for k, v in result.items()}))


if __name__ == "__main__":
    main()
