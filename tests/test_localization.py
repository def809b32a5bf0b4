"""Localization: the scan matcher recovers known offsets and kidnapped starts, it follows
the scan and not the true pose, odometry-only runs are unchanged to the bit, unmapped
walls stay out of the map, and bad settings are refused naming their key."""

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from test_scene import cluttered_world

from pcnav.config import RobotConfig, ScanMatchConfig, ScannerConfig, load_config
from pcnav.errors import ConfigError, PcnavError
from pcnav.experiment.records import pose_errors
from pcnav.experiment.trial import Session
from pcnav.sim.localization import beam_angles, check_scanner_range
from pcnav.sim.scan_match import EdgeGrid, match_points
from pcnav.sim.simulator import Simulator
from pcnav.sim.world import load_world

REPO = Path(__file__).resolve().parents[1]
DYNAMIC = RobotConfig(motion="dynamic", shape="body")
SCANNING = dataclasses.replace(DYNAMIC, localization="scan_match")
WORLD = cluttered_world(20)
START = np.array([0.0, 0.0])


def free_walk(sim, rng, actions):
    """Take ``actions`` random free actions; (actions, 6) true pose | believed pose."""
    poses = []
    for _ in range(actions):
        free = np.flatnonzero(sim.action_mask())
        sim.step(int(free[rng.integers(len(free))]))
        poses.append(np.concatenate([sim.true_pose(), sim.pose()]))
    return np.array(poses)


def heading_gap(a, b):
    return abs(math.remainder(a - b, 2.0 * math.pi))


@pytest.fixture(scope="module")
def scanning_sim():
    with Simulator(WORLD, SCANNING) as sim:
        yield sim


@pytest.mark.parametrize("offset", [(0.03, -0.02, 0.05), (-0.02, 0.03, -0.08), (0.0, 0.035, 0.0),
                                    (0.01, 0.01, math.radians(30.0))])
def test_the_matcher_recovers_a_known_offset(scanning_sim, offset):
    """A scan at the true pose, matched from a prior a few cm and degrees off (or 30
    degrees: an in-place turn's slip, found by the heading search), lands on it."""
    sim = scanning_sim
    sim.reset(START, 0.3, scan_rng=np.random.default_rng(1))
    truth = sim.true_pose()
    ranges = sim.scanner.scan(truth, np.random.default_rng(2))
    match = sim.matcher.estimate(ranges, truth + np.array(offset))
    assert match.accepted and match.inlier_share > 0.9
    assert math.dist(match.pose[:2], truth[:2]) < 0.005
    assert heading_gap(match.pose[2], truth[2]) < math.radians(0.5)


def test_a_large_correction_is_spread_over_actions(scanning_sim):
    """A prior 10 cm off: the first match moves the belief max_correction (4 cm) toward the
    scan's pose, and three matches reach it."""
    sim = scanning_sim
    sim.reset(START, 0.0, scan_rng=np.random.default_rng(1))
    truth = sim.true_pose()
    belief = truth + np.array([0.10, 0.0, 0.0])
    gaps = []
    for seed in range(3):
        belief = sim.matcher.estimate(sim.scanner.scan(truth, np.random.default_rng(seed)),
                                      belief).pose
        gaps.append(math.dist(belief[:2], truth[:2]))
    assert gaps[0] == pytest.approx(0.06, abs=0.003)
    assert gaps[1] == pytest.approx(0.02, abs=0.003) and gaps[2] < 0.005


def test_compiled_matcher_equals_its_python_twin(scanning_sim):
    sim = scanning_sim
    sim.reset(START, 0.0, scan_rng=np.random.default_rng(1))
    truth = sim.true_pose()
    ranges = sim.scanner.scan(truth, np.random.default_rng(3))
    valid = np.isfinite(ranges)
    points = sim.matcher.mount + ranges[valid, None] * sim.matcher.directions[valid]
    grid = sim.matcher.map
    args = (points, grid.edges, grid.offsets, grid.indices, grid.x0, grid.y0, grid.cell,
            grid.columns, grid.rows, truth + np.array([0.02, 0.01, 0.03]), 12, 0.05, 0.25, 0.04)
    compiled, python = match_points(*args), match_points.py_func(*args)
    np.testing.assert_allclose(compiled[0], python[0], rtol=0, atol=1e-12)
    assert compiled[1] == python[1] and compiled[2] == pytest.approx(python[2], abs=1e-12)


def test_a_kidnapped_start_converges_within_ten_actions():
    """Told it starts 5 cm and 5 degrees from where it is, the robot knows where it is to
    within 2 cm and 2 degrees after 10 actions (at 2 % wheel slip and encoder noise)."""
    robot = dataclasses.replace(SCANNING, wheel_slip=0.02, encoder_noise=0.02)
    with Simulator(WORLD, robot) as sim:
        wrong = np.array([START[0] + 0.05, START[1], math.radians(5.0)])
        sim.reset(START, 0.0, rng=np.random.default_rng(5), scan_rng=np.random.default_rng(6),
                  believed=wrong)
        poses = free_walk(sim, np.random.default_rng(7), 10)
    assert math.dist(poses[-1, :2], poses[-1, 3:5]) < 0.02
    assert heading_gap(poses[-1, 2], poses[-1, 5]) < math.radians(2.0)


def test_the_estimate_follows_the_scan_not_the_true_pose():
    """Scans rendered 10 cm beside the true pose: the estimate follows the scans, so the
    estimator cannot be reading the true pose."""
    shift = np.array([0.10, 0.0, 0.0])
    with Simulator(WORLD, dataclasses.replace(SCANNING, wheel_slip=0.02)) as sim:
        render = sim.scanner.scan
        sim.scanner.scan = lambda true_pose, rng: render(true_pose - shift, rng)
        sim.reset(START, 0.0, rng=np.random.default_rng(1), scan_rng=np.random.default_rng(2),
                  believed=START.tolist() + [0.0] - shift)
        poses = free_walk(sim, np.random.default_rng(3), 10)
    believed_minus_rendered = poses[:, 3:5] - (poses[:, :2] - shift[:2])
    assert np.hypot(*believed_minus_rendered.T).max() < 0.01
    assert np.hypot(*(poses[:, 3:5] - poses[:, :2]).T).min() > 0.08


def test_odometry_runs_are_unchanged_to_the_bit():
    """60 random actions at 2 % noise, localization 'odometry': the true and odometry poses
    of actions 10 and 60 as pcnav computed them before it had a scanner (commit d8c774b),
    whatever the [scanner] and [scan_match] settings."""
    robot = dataclasses.replace(DYNAMIC, wheel_slip=0.02, encoder_noise=0.02)
    before = [[0.27887207184782725, -0.013568421603520456, -0.22984119437871683,
               0.2635370983682114, 0.02278072125830959, 0.002886133882271671],
              [0.3592080284951436, 0.46854450620159843, 1.6475433119688516,
               0.3221336719886924, 0.4961082888688446, 1.5682707995730356]]
    for scanner in (ScannerConfig(), ScannerConfig(beams=8, max_range=0.5)):
        with Simulator(WORLD, robot, scanner=scanner,
                       scan_match=ScanMatchConfig(iterations=1)) as sim:
            sim.reset(START, rng=np.random.default_rng(4))
            poses = free_walk(sim, np.random.default_rng(3), 60)
            assert sim.scanner is None and sim.rejected_matches == 0
        np.testing.assert_array_equal(poses[[9, 59]], before)


def test_scan_matching_holds_the_pose_under_slip():
    """200 random actions at 5 % wheel slip and encoder noise: odometry drifts by cm, the
    scan-matching robot stays within 1 cm, the perfect fix at 0."""
    errors = {}
    for localization in ("odometry", "scan_match", "true_pose"):
        robot = dataclasses.replace(DYNAMIC, wheel_slip=0.05, encoder_noise=0.05,
                                    localization=localization)
        with Simulator(WORLD, robot) as sim:
            sim.reset(START, rng=np.random.default_rng(8), scan_rng=np.random.default_rng(9))
            poses = free_walk(sim, np.random.default_rng(10), 200)
        errors[localization] = np.hypot(*(poses[:, :2] - poses[:, 3:5]).T)
    assert errors["odometry"][-1] > 0.03
    assert errors["scan_match"].max() < 0.01
    assert errors["true_pose"].max() == 0.0


def test_a_scan_is_deterministic_and_noise_free_when_asked(scanning_sim):
    sim = scanning_sim
    sim.reset(START, 0.0, scan_rng=np.random.default_rng(0))
    truth = sim.true_pose()
    a = sim.scanner.scan(truth, np.random.default_rng(11))
    b = sim.scanner.scan(truth, np.random.default_rng(11))
    np.testing.assert_array_equal(a, b)
    assert len(a) == ScannerConfig().beams and np.isfinite(a).mean() > 0.95
    # Every return lies on a wall: the matcher finds the true pose with all inliers.
    match = sim.matcher.estimate(a, truth)
    assert match.inlier_share > 0.95 and match.residual < 0.02


def test_beam_angles_cover_the_field_of_view():
    full = beam_angles(ScannerConfig(beams=4))
    np.testing.assert_allclose(full, [-math.pi, -math.pi / 2, 0.0, math.pi / 2])
    ahead = beam_angles(ScannerConfig(beams=3, field_of_view=180.0))
    np.testing.assert_allclose(ahead, [-math.pi / 2, 0.0, math.pi / 2])


def test_the_edge_grid_pairs_a_point_with_its_nearest_wall():
    """One wall along y = 0 from x = 0 to 1: a point 3 cm above it is paired at 3 cm, and
    one 1 m away is an outlier."""
    grid = EdgeGrid(np.array([[0.0, 0.0, 1.0, 0.0]]), (-0.5, 1.5, -0.5, 0.5), reach=0.2)
    points = np.array([[0.5, 0.03]])
    pose, inliers, rms = grid.match(points, np.zeros(3), iterations=1, inlier_distance=0.05,
                                    prior_weight_xy=1e6, prior_weight_heading=1e6)
    assert inliers == 1 and rms == pytest.approx(0.03, abs=1e-4)
    _, inliers, rms = grid.match(np.array([[0.5, 1.0]]), np.zeros(3), iterations=1,
                                 inlier_distance=0.05, prior_weight_xy=1.0,
                                 prior_weight_heading=1.0)
    assert inliers == 0 and rms == math.inf


def test_unmapped_walls_are_in_the_scene_but_not_the_map():
    world = load_world(REPO / "worlds" / "localization" / "M204-box.toml")
    plain = load_world(REPO / "worlds" / "M204.toml")
    assert len(world.walls) == len(plain.walls) + 4
    np.testing.assert_array_equal(world.map_walls(), plain.walls)
    assert len(world.edges()) == len(plain.edges()) + 16
    np.testing.assert_array_equal(world.map_edges(), plain.edges())


def test_a_wrong_map_leaves_the_estimate_near_the_true_pose():
    """Beside the unmapped box the matcher takes its returns for outliers; where they are
    more than 30 % of a scan the gate refuses the match and odometry carries the pose
    (measured: 6 of 150 refused, the inlier share down to 0.67 from 1.0 without the box),
    and 150 actions at 2 % noise keep the pose within 3 cm (measured: 20 mm at most,
    3.7 mm median; 5.4 and 2.1 mm without the box)."""
    world = load_world(REPO / "worlds" / "localization" / "M204-box.toml")
    robot = dataclasses.replace(SCANNING, wheel_slip=0.02, encoder_noise=0.02)
    shares = []
    with Simulator(world, robot) as sim:
        sim.reset((0.7, -0.6), rng=np.random.default_rng(1), scan_rng=np.random.default_rng(2))
        rng = np.random.default_rng(3)
        poses = []
        for _ in range(150):
            poses.append(free_walk(sim, rng, 1)[0])
            shares.append(sim.last_match.inlier_share)
        assert sim.rejected_matches > 0
    poses = np.array(poses)
    assert min(shares) < 0.85
    assert np.hypot(*(poses[:, :2] - poses[:, 3:5]).T).max() < 0.03


def test_pose_errors_of_an_episode():
    true_xy = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    believed = np.array([[0.0, 0.0], [1.0, 0.3], [2.0, 0.1]])
    assert pose_errors(true_xy, believed) == pytest.approx((0.1, 0.3))


def test_a_trial_reports_pose_errors_and_is_deterministic():
    cfg = load_config(None, ["robot.motion='dynamic'", "robot.shape='body'",
                             "robot.localization='scan_match'", "robot.wheel_slip=0.02",
                             "protocol.max_actions=60",
                             f"protocol.worlds=['{REPO}/worlds/M204.toml']"])
    rows = []
    for _ in range(2):
        session = Session(cfg)
        try:
            result = session.run_trial(cfg.protocol.worlds[0], 1000, 0)
        finally:
            session.close()
        rows.append([e.row() for e in result.episodes])
    assert [{k: v for k, v in r.items() if k != "seconds"} for r in rows[0]] == \
        [{k: v for k, v in r.items() if k != "seconds"} for r in rows[1]]
    assert all(0.0 <= r["pose_error"] <= r["max_pose_error"] < 0.02 for r in rows[0])


@pytest.mark.parametrize("overrides, key", [
    (["robot.localization='scan_match'"], "robot.localization"),
    (["robot.localizations=['odometry', 'true_pose']"], "robot.localizations"),
    (["robot.motion='dynamic'", "robot.shape='body'", "scanner.beams=0"], "scanner.beams"),
    (["robot.motion='dynamic'", "robot.shape='body'", "scanner.max_range=0.04"],
     "scanner.max_range"),
    (["robot.motion='dynamic'", "robot.shape='body'", "robot.localization='scan_match'",
      "scan_match.max_correction=0.05"], "scan_match.max_correction"),
])
def test_bad_localization_settings_are_refused_naming_the_key(overrides, key):
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        load_config(None, overrides)


def test_the_simulator_checks_localization_by_the_configs_rules():
    """A bare robot config is checked against the config's rules (check_robot): the
    kinematic robot cannot localize, and the scanner, mounted on the URDF's body 0.055 m
    above the floor, needs walls taller than that, whether loaded or simulated."""
    with pytest.raises(ConfigError, match="^robot config: robot.localization, robot.motion: "
                       "localization other than 'odometry'"):
        Simulator(WORLD, RobotConfig(shape="body", localization="true_pose"))
    low = "the scanner's beams run 0.055 m above the floor"
    with pytest.raises(ConfigError, match=f"^robot config: robot.wall_height, "
                       f"robot.localization: {low}"):
        Simulator(WORLD, dataclasses.replace(SCANNING, wall_height=0.05))
    with pytest.raises(ConfigError, match=f"robot.wall_height, robot.localization: {low}"):
        load_config(None, ["robot.motion='dynamic'", "robot.shape='body'",
                           "robot.localization='scan_match'", "robot.wall_height=0.05",
                           "robot.sensor_height=0.02"])


def test_a_scanner_range_short_of_the_arena_is_refused():
    world = load_world(REPO / "worlds" / "M204.toml")
    check_scanner_range(world, ScannerConfig())
    with pytest.raises(ConfigError, match=r"scanner\.max_range: 0\.2 m does not reach"):
        check_scanner_range(world, ScannerConfig(max_range=0.2))
    with pytest.raises(ConfigError, match=r"scanner\.max_range"):
        Simulator(world, SCANNING, scanner=ScannerConfig(max_range=0.2))


def test_a_scanning_robot_needs_its_scanner_generator():
    with Simulator(WORLD, SCANNING) as sim:
        sim.reset(START)
        with pytest.raises(PcnavError, match="scan_rng"):
            sim.step(int(np.flatnonzero(sim.action_mask())[0]))


def test_the_gate_refuses_a_scan_the_map_cannot_explain(scanning_sim):
    """Ringed by something the map lacks (90 % of the beams return at 0.15-0.25 m), the
    robot's match is refused: the pose stays the prediction, and is counted."""
    sim = scanning_sim
    sim.reset(START, 0.0, scan_rng=np.random.default_rng(1))
    truth = sim.true_pose()
    ranges = sim.scanner.scan(truth, np.random.default_rng(4))
    rng = np.random.default_rng(5)
    ringed = rng.random(len(ranges)) < 0.9
    ranges[ringed] = rng.uniform(0.15, 0.25, ringed.sum())
    prior = truth + np.array([0.01, 0.0, 0.0])
    rejected = sim.matcher.rejected
    match = sim.matcher.estimate(ranges, prior)
    assert not match.accepted and match.inlier_share < 0.5
    np.testing.assert_array_equal(match.pose, prior)
    assert sim.matcher.rejected == rejected + 1
