"""The simulator the episode runner drives: a world, a robot and its action mask.

One PyBullet client per Simulator (headless unless ``gui``), so simulators side by
side share nothing. Motion is dynamic (wheels, odometry) or kinematic (exact
0.08 m moves) as ``robot.motion`` says; the scene and the mask are the same for both.
Dynamic motion may add odometry noise ([robot] wheel_slip, encoder_noise), drawn from
the generator given to :meth:`Simulator.reset`, and may correct its odometry once per
action ([robot] localization): by matching a range scan against the world file's walls
(pcnav.sim.localization), or, as a ceiling for studies, from the true pose.
"""

from __future__ import annotations

import numpy as np

from pcnav.config import RobotConfig, ScanMatchConfig, ScannerConfig, check_robot, scanner_mount
from pcnav.errors import PcnavError
from pcnav.geometry import action_mask
from pcnav.sim.localization import (
    RangeScanner,
    ScanMatcher,
    check_scanner_range,
)
from pcnav.sim.robot import DynamicRobot, KinematicRobot, wrap
from pcnav.sim.scan_match import Match
from pcnav.sim.scene import Scene, connect
from pcnav.sim.sensing import RaySensor
from pcnav.sim.world import World

CORNERED_TOLERANCE = 0.001
"""A cornered dynamic robot may take every action within this of the most room (m)."""


class Simulator:
    """A world and a robot in one PyBullet client.

    world: the maze; robot: the robot config; scanner, scan_match: the range scanner's
    and the scan matcher's settings (read when robot.localization = 'scan_match';
    default: their defaults); gui: open PyBullet's window instead of running headless.
    The robot starts at the world's first start (or the arena's centre), heading 0.
    """

    def __init__(self, world: World, robot: RobotConfig, *,
                 scanner: ScannerConfig | None = None, scan_match: ScanMatchConfig | None = None,
                 gui: bool = False):
        check_robot(robot, scanner, scan_match)  # the config's rules, once: none is checked below
        self.config = robot
        self.scanner: RangeScanner | None = None
        self.matcher: ScanMatcher | None = None
        self.last_match: Match | None = None  # the latest scan match, accepted or not
        self._scan_rng: np.random.Generator | None = None
        self.client = connect(gui)
        try:
            self.sensor = RaySensor(self.client, robot)
            self.scene = Scene(self.client, robot)
            self.scene.load_world(world)
            motion = DynamicRobot if robot.motion == "dynamic" else KinematicRobot
            self.robot = motion(self.client, self.scene, robot)
            if robot.localization == "scan_match":
                self._mount_scanner(scanner or ScannerConfig(), scan_match or ScanMatchConfig())
                self._load_map(world)
        except BaseException:
            self.client.disconnect()
            raise
        self._moves = 0  # counts moves and resets: what action_mask() sensed is for _moves
        self._sensed: tuple | None = None  # (_moves, free distances, plain mask) last sensed
        self.reset(self._home(world))

    def _mount_scanner(self, scanner: ScannerConfig, scan_match: ScanMatchConfig) -> None:
        mount = scanner_mount()
        self.scanner = RangeScanner(self.client, scanner, mount, self.robot.wheel_radius)
        self.matcher = ScanMatcher(scan_match, scanner, mount)

    def _load_map(self, world: World) -> None:
        check_scanner_range(world, self.scanner.cfg)
        self.matcher.load_map(world)

    @property
    def world(self) -> World:
        """The world currently loaded."""
        return self.scene.world

    @staticmethod
    def _home(world: World) -> np.ndarray:
        if len(world.starts):
            return np.asarray(world.starts[0], dtype=float)
        x0, x1, y0, y1 = world.arena
        return np.array([0.5 * (x0 + x1), 0.5 * (y0 + y1)])

    @property
    def noisy(self) -> bool:
        """True when the robot draws odometry noise (it then needs ``reset(..., rng=)``)."""
        return self.robot.noisy

    def reset(self, xy, heading: float = 0.0, *, rng: np.random.Generator | None = None,
              scan_rng: np.random.Generator | None = None, believed=None) -> None:
        """Place the robot at rest at ``xy`` (m) with ``heading`` (rad); odometry starts here.

        rng: the generator of the robot's noise draws from now on (None: keep the current
        one); a noisy robot refuses to act before it has one. A noiseless robot never
        draws from it. scan_rng: likewise, the generator of the scanner's range noise and
        dropped beams ('scan_match' localization only). believed: the pose (x, y,
        heading) the robot believes it starts at, if not the true one (a kidnapped
        start); a scan-matching robot then localizes at once.
        """
        self.robot.reset(xy, heading, rng)
        if scan_rng is not None:
            self._scan_rng = scan_rng
        if believed is not None:
            self.robot.correct_pose(believed)
        if self.matcher is not None and self._scan_rng is not None:
            self._localize()
        self._moves += 1

    def load_world(self, world: World) -> None:
        """Swap in another world's walls (same client); reset() the robot before stepping."""
        self.scene.load_world(world)
        if self.matcher is not None:
            self._load_map(world)
        self._moves += 1

    def _localize(self) -> None:
        """Correct the pose the robot decides with: a scan matched from the odometric
        prediction, or the true pose ('true_pose', the ceiling)."""
        if self.config.localization == "true_pose":
            self.robot.correct_pose(self.robot.true_pose())
        elif self.matcher is not None:
            if self._scan_rng is None:
                raise PcnavError("robot.localization = 'scan_match' needs the scanner's noise "
                                 "generator: Simulator.reset(xy, heading, scan_rng=...)")
            ranges = self.scanner.scan(self.robot.true_pose(), self._scan_rng)
            self.last_match = self.matcher.estimate(ranges, self.robot.pose())
            if self.last_match.accepted:
                self.robot.correct_pose(self.last_match.pose)

    @property
    def rejected_matches(self) -> int:
        """Scan matches the gate refused since the simulator was made (0 without one)."""
        return self.matcher.rejected if self.matcher is not None else 0

    def action_mask(self) -> np.ndarray:
        """(8,) bool: action j is free, from one ray cast batch at the TRUE position.

        Heading j is where action j really drives: theta_j turned by the robot's heading
        error (true - odometric; 0 in kinematic mode), see :mod:`pcnav.sim.sensing`.

        A free move can always be undone in exact geometry, but a robot can still end
        cornered, no action free: a dynamic robot drifts off the lattice of exact moves
        (millimetres; centimetres with odometry noise), and PyBullet's ray test can
        report a hit at distance 0 for a ray that starts within a millimetre of a wall
        face and runs along it (seen once, in a kinematic body trial). The robot
        then gets the action(s) with the most room (within 1 mm), and :meth:`step`
        drives such an action only as far as the room allows.
        """
        xy, offset = self._sensor_pose()
        free = self.sensor.free_distances(xy, offset)
        mask = action_mask(free, self.sensor.step, self.sensor.footprint.clearance)
        self._sensed = (self._moves, free, mask)
        return mask if mask.any() else free >= free.max() - CORNERED_TOLERANCE

    def free_distances(self) -> np.ndarray:
        """(8,) free distance along each action's true heading (m), at most ray_range."""
        return self.sensor.free_distances(*self._sensor_pose())

    def _sensor_pose(self) -> tuple[tuple[float, float], float]:
        """True position and heading error (true - odometric) the rays are cast with."""
        x, y, heading = self.robot.true_pose()
        return (x, y), wrap(heading - self.robot.pose()[2])

    def step(self, action: int) -> int:
        """Execute action j (turn to j pi/4, drive step, stop); robot-wall contact points seen
        (dynamic: summed over the action's physics steps; kinematic: at the new position).

        The robot moves the full step when the action is free, and otherwise (the
        cornered case of :meth:`action_mask`) only the room it has: the free distance less
        the clearance, possibly 0 (it then only turns).
        """
        if self._sensed is None or self._sensed[0] != self._moves:
            self.action_mask()  # not sensed since the last move
        _, free, mask = self._sensed
        self._moves += 1
        if mask[action]:
            contacts = self.robot.execute(int(action))
        else:
            room = free[action] - self.sensor.footprint.clearance
            contacts = self.robot.execute(int(action),
                                          distance=min(self.sensor.step, max(room, 0.0)))
        if self.config.localization != "odometry":
            self._localize()
        return contacts

    def pose(self) -> np.ndarray:
        """(3,) x, y, heading as the learner sees it: odometry, corrected by the localizer
        if there is one (dynamic), or exact (kinematic)."""
        return self.robot.pose()

    def true_pose(self) -> np.ndarray:
        """(3,) ground-truth x, y, heading (m, rad)."""
        return self.robot.true_pose()

    def close(self) -> None:
        """Disconnect the client (idempotent)."""
        if self.client is not None:
            self.client.disconnect()
            self.client = None

    def __enter__(self) -> Simulator:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
