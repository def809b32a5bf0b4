"""The rules between config keys, checked whenever a config is loaded, so a config that
cannot run is refused before anything runs or is written; and what the robot's keys mean
for its action mask (:func:`footprint_of`), and what the protocol's keys make of an
episode's cap and a world's replay budget (:func:`episode_cap`, :func:`world_budget`).

A value alone is checked where its key is declared (type and bounds, pcnav.config.schema);
here are the rules that involve several keys (motion and shape, the step and the
mask's reach, the footprint's rays and the walls, the physics step and the robot's
speeds, the scanner and the walls) and the strict bounds a key's inclusive ``min``
cannot say (> 0, 64 bits). Each broken rule names its keys and, where a bundled config
does what was meant, that config. The simulator, given a bare robot config, checks the
same rules once (:func:`check_robot`), and no rule again.
"""

from __future__ import annotations

import math
from collections.abc import Iterator

from pcnav.config.bundled import scanner_mount, urdf_dimensions
from pcnav.config.loading import RULES, Config, register_rules
from pcnav.config.schema import (
    PAPER_PLACE_CELLS,
    STEP_SLACK,
    PlaceCellConfig,
    ProtocolConfig,
    RobotConfig,
    ScanMatchConfig,
    ScannerConfig,
)
from pcnav.config.strategies import STRATEGIES
from pcnav.errors import ConfigError
from pcnav.geometry import Footprint

INT64_MAX = 2**63 - 1
"""Budgets, trial counts and action caps are 64-bit integers in the kernels and the store."""

DYNAMIC_POSITIVE = ("wheel_torque", "max_speed", "max_acceleration", "max_turn_rate",
                    "max_turn_acceleration", "turn_tolerance", "drive_tolerance", "stop_speed",
                    "action_timeout")
"""[robot] keys dynamic motion needs > 0: at 0 the wheels never move, or never stop."""

SET_BODY = "--set robot.shape='\"body\"'"

ROBOT_SECTIONS = ("robot", "scanner", "scan_match")
"""The sections the simulator is given (:func:`check_robot`)."""


def footprint_of(robot: RobotConfig) -> Footprint:
    """The footprint the action mask checks: the point robot (clearance = margin; with
    point_sweep its contact sphere's width, three rays) or the
    body (clearance = body_radius + margin ahead, rays over +-(body_radius + side_margin)
    across).

    ``side_margin`` is the sideways clearance kept along a move: with the default
    (= margin) a heading error while driving cannot bring the body's side onto a wall
    that runs just outside its footprint; with 0 the corridor is the body's own width,
    and the robot rounds wall tips as closely as its body allows.
    """
    if robot.shape == "point":
        if robot.point_sweep:
            return Footprint(radius=robot.point_radius, clearance=robot.margin, rays=3)
        return Footprint(radius=0.0, clearance=robot.margin, rays=1)
    return Footprint(radius=robot.body_radius + robot.side_margin,
                     clearance=robot.body_radius + robot.margin, rays=robot.footprint_rays)


def footprint_sight(place_cells: PlaceCellConfig, robot: RobotConfig) -> float:
    """The footprint radius (m) that footprint fields close gaps for (a gap narrower than
    twice it): the body's, with place_cells.fields = 'footprint'; 0 otherwise (the point
    robot's footprint fields are line-of-sight fields)."""
    if place_cells.fields == "footprint" and robot.shape == "body":
        return footprint_of(robot).radius
    return 0.0


def episode_cap(protocol: ProtocolConfig, optimum: int) -> int:
    """The most actions an episode from a start whose optimum is ``optimum`` actions may
    take: protocol.max_actions, or with protocol.cap_per_optimum > 0
    max(max_actions, ceil(cap_per_optimum x optimum))."""
    if protocol.cap_per_optimum <= 0.0:
        return protocol.max_actions
    return max(protocol.max_actions, math.ceil(protocol.cap_per_optimum * optimum - 1e-9))


def world_budget(protocol: ProtocolConfig, budget: int, cells: int) -> int:
    """The replay events a world of ``cells`` place cells gets for the listed ``budget``:
    ``budget`` itself (protocol.budget_scale = 'fixed'), or budget x cells / 560 rounded
    to the nearest whole event, halves up ('place_cells'; exact in integers)."""
    if protocol.budget_scale == "fixed":
        return int(budget)
    return _per_paper_cells(budget, cells)


def _per_paper_cells(value: int, cells: int) -> int:
    """value x cells / 560, rounded to the nearest whole number, halves up (exact in
    integers): what ``cells`` place cells get of what the paper's 560 get."""
    return (2 * int(value) * int(cells) + PAPER_PLACE_CELLS) // (2 * PAPER_PLACE_CELLS)


def world_patience(protocol: ProtocolConfig, cells: int) -> int:
    """The actions a world's exploration walk of ``cells`` place cells waits for a new
    cell: protocol.explore_patience itself (protocol.explore_scale = 'fixed'), or
    explore_patience x cells / 560 rounded as :func:`world_budget` rounds ('place_cells')."""
    if protocol.explore_scale == "fixed":
        return protocol.explore_patience
    return _per_paper_cells(protocol.explore_patience, cells)


def cap_text(protocol: ProtocolConfig) -> str:
    """The cap in words: '4000' or 'max(4000, 75 x the start's optimum)'."""
    if protocol.cap_per_optimum <= 0.0:
        return f"{protocol.max_actions}"
    return f"max({protocol.max_actions}, {protocol.cap_per_optimum:g} x the start's optimum)"


def check_robot(robot: RobotConfig, scanner: ScannerConfig | None = None,
                scan_match: ScanMatchConfig | None = None) -> None:
    """Raise a one-line ConfigError for the first rule a bare robot config (with the
    scanner's and the scan matcher's settings; default: their defaults) breaks: every
    rule of :data:`RULES` whose keys all lie in those sections, as a loaded config is
    checked. A rule that also involves another section (world.wall_thickness) is checked
    where the whole config is."""
    cfg = Config(robot=robot, scanner=scanner or ScannerConfig(),
                 scan_match=scan_match or ScanMatchConfig())
    for keys, reason in (broken for check in RULES for broken in check(cfg)):
        if all(key.partition(".")[0] in ROBOT_SECTIONS for key in keys):
            raise ConfigError(f"robot config: {', '.join(keys)}: {reason}")


@register_rules
def broken_rules(cfg: Config) -> Iterator[tuple[tuple[str, ...], str]]:
    """(keys, reason) of every rule ``cfg`` breaks, keys as ``section.key``."""
    robot, protocol = cfg.robot, cfg.protocol
    dynamic = robot.motion == "dynamic"
    for key in ("step", "time_step"):
        if getattr(robot, key) <= 0.0:
            yield (f"robot.{key}",), f"must be > 0, not {getattr(robot, key)!r}"
    if cfg.place_cells.radius <= 0.0:
        yield ("place_cells.radius",), f"must be > 0, not {cfg.place_cells.radius!r}"
    if min(cfg.place_cells.spacing) <= 0.0:
        yield ("place_cells.spacing",), f"must be > 0, not {list(cfg.place_cells.spacing)!r}"
    for key, values in (("budgets", protocol.budgets), ("trials", [protocol.trials]),
                        ("max_actions", [protocol.max_actions])):
        for value in values:
            if value > INT64_MAX:
                yield ((f"protocol.{key}",),
                       f"{float(value):g} does not fit in 64 bits (at most 2**63 - 1)")
    if 0.0 < protocol.cap_per_optimum < 1.0:
        yield (("protocol.cap_per_optimum",), "must be 0 (every episode capped at "
               "protocol.max_actions) or at least 1 (a cap below a start's optimum would cap "
               f"every episode from it), not {protocol.cap_per_optimum:g}")
    if dynamic and robot.shape != "body":
        yield (("robot.motion", "robot.shape"), "dynamic motion drives the wheeled robot, which "
               f"needs robot.shape = \"body\": use table1_dynamic, or add {SET_BODY}")
    if dynamic and robot.body_radius < urdf_dimensions()[2] - 1e-12:
        yield (("robot.motion", "robot.body_radius"), "dynamic motion drives the URDF body of "
               f"radius {urdf_dimensions()[2]:g} m: robot.body_radius must be >= "
               f"{urdf_dimensions()[2]:g}, not {robot.body_radius:g} (table1_dynamic uses 0.05)")
    replay = cfg.replay
    if replay.bound_rule == "shift" and replay.actor_bound <= 0.0:
        yield (("replay.bound_rule", "replay.actor_bound"), "the 'shift' rule keeps the actor "
               "within actor_bound, which is 0 (unbounded): set replay.actor_bound > 0")
    if replay.bound_rule not in STRATEGIES[replay.strategy].bound_rules:
        yield (("replay.bound_rule", "replay.strategy"), f"the '{replay.bound_rule}' rule is "
               f"applied by the path-matrix replay kernel only, not by '{replay.strategy}' replay")
    if replay.follow_policy and not STRATEGIES[replay.strategy].follows_policy:
        yield (("replay.follow_policy", "replay.strategy"), "draws that follow the actor are "
               "made by forward path-matrix replay ('path-matrix', 'johnson-redish'), not by "
               f"'{replay.strategy}' replay")
    noisy = [k for k in ("wheel_slip", "encoder_noise", "noise_levels") if getattr(robot, k)]
    if noisy and not dynamic:
        yield ((*(f"robot.{k}" for k in noisy), "robot.motion"), "odometry noise needs "
               "robot.motion = \"dynamic\" (the kinematic robot moves exactly): use "
               "odometry_noise, or table1_dynamic with the noise set")
    corrected = [k for k, used in (("localization", {robot.localization}),
                                   ("localizations", set(robot.localizations)))
                 if used - {"odometry"}]
    if corrected and not dynamic:
        yield ((*(f"robot.{k}" for k in corrected), "robot.motion"), "localization other than "
               "'odometry' corrects the odometry of a wheeled robot, and the "
               "kinematic robot moves exactly: it needs robot.motion = \"dynamic\" (use "
               "odometry_noise or table1_dynamic)")
    if dynamic:
        yield from _dynamic_rules(cfg)
    yield from _mask_rules(cfg)
    yield from _scanner_rules(cfg)


def _scanner_rules(cfg: Config) -> Iterator[tuple[tuple[str, ...], str]]:
    """The scanner reaches past the body, and its beams are not all dropped; the scan
    matcher's gate can be met. (Whether max_range covers an arena is checked with the
    world: pcnav.sim.localization.check_scanner_range.)"""
    scanner, match = cfg.scanner, cfg.scan_match
    if scanner.max_range <= cfg.robot.body_radius:
        yield (("scanner.max_range", "robot.body_radius"), "the scanner's beams start inside "
               f"the body: scanner.max_range must be > {cfg.robot.body_radius:g} m, not "
               f"{scanner.max_range:g}")
    if match.inlier_distance <= 0.0:
        yield (("scan_match.inlier_distance",), f"must be > 0, not {match.inlier_distance!r}")
    if match.prior_position <= 0.0 or match.prior_heading <= 0.0:
        yield (("scan_match.prior_position", "scan_match.prior_heading"), "the prior's stds "
               "must be > 0 (a std of 0 would ignore the scan)")
    reach = (STEP_SLACK - 1.0) * cfg.robot.step
    scanning = "scan_match" in {cfg.robot.localization, *cfg.robot.localizations}
    height = urdf_dimensions()[0] + scanner_mount()[2] if scanning else 0.0
    if scanning and not 0.0 < height < cfg.robot.wall_height:
        yield (("robot.wall_height", "robot.localization"), "the scanner's beams run "
               f"{height:g} m above the floor (the URDF's wheel radius and scanner frame), "
               f"so scan matching needs walls taller: robot.wall_height must be > {height:g} "
               f"m, not {cfg.robot.wall_height:g}")
    if scanning and match.max_correction > reach + 1e-12:
        yield (("scan_match.max_correction", "robot.step"), "a believed step may exceed a "
               f"step by {STEP_SLACK - 1.0:g} steps at most (the path matrix's reach): "
               f"scan_match.max_correction must be <= {reach:g} m, not "
               f"{match.max_correction:g}")


def _mask_rules(cfg: Config) -> Iterator[tuple[tuple[str, ...], str]]:
    """The action mask's rays: they reach past one step, lie below the walls' tops and
    lie close enough together that no wall end slips between them."""
    robot = cfg.robot
    footprint = footprint_of(robot)
    reach_keys = ("robot.margin",) if robot.shape == "point" else ("robot.body_radius",
                                                                    "robot.margin")
    needed = robot.step + footprint.clearance
    if robot.step > 0.0 and robot.ray_range <= needed:
        yield (("robot.ray_range", "robot.step", *reach_keys), f"the mask's rays must reach "
               f"past one step and the clearance: robot.ray_range must be > {needed:g} m "
               f"(step {robot.step:g} + clearance {footprint.clearance:g}), not "
               f"{robot.ray_range:g}")
    if not 0.0 < robot.sensor_height < robot.wall_height:
        yield (("robot.sensor_height", "robot.wall_height"), "the mask's rays run at "
               "robot.sensor_height, which must lie between the floor and robot.wall_height "
               f"({robot.wall_height:g} m), not at {robot.sensor_height:g}")
    if robot.shape == "point" and robot.point_radius >= robot.margin:
        yield (("robot.point_radius", "robot.margin"), "the point robot's contact sphere must "
               f"be smaller than the clearance the mask keeps ({robot.margin:g} m), or moves "
               f"the mask allows touch walls: robot.point_radius must be < {robot.margin:g}, "
               f"not {robot.point_radius:g}")
    if robot.shape == "body":
        gap = 2.0 * footprint.radius / (footprint.rays - 1)
        thickness = cfg.world.wall_thickness
        if gap > thickness + 1e-12:
            needed_rays = (f"robot.footprint_rays must be >= "
                           f"{math.ceil(2.0 * footprint.radius / thickness - 1e-9) + 1}"
                           if thickness > 0.0 else "walls need a thickness")
            yield (("robot.footprint_rays", "robot.body_radius", "robot.side_margin",
                    "world.wall_thickness"),
                   f"the footprint's rays lie {gap * 1000:.3g} mm apart, farther than a wall "
                   f"is thick ({thickness * 1000:g} mm), so a wall end could slip between "
                   f"them: {needed_rays}")


def _dynamic_rules(cfg: Config) -> Iterator[tuple[tuple[str, ...], str]]:
    """Dynamic motion: speeds and limits that move and stop the wheels, and a physics
    step short against one action."""
    robot = cfg.robot
    for key in DYNAMIC_POSITIVE:
        if getattr(robot, key) <= 0.0:
            yield (("robot.motion", f"robot.{key}"), f"dynamic motion needs robot.{key} > 0, "
                   f"not {getattr(robot, key)!r}")
    if robot.turn_tolerance >= math.pi / 8:
        yield (("robot.motion", "robot.turn_tolerance"), "a turn must end nearer its heading "
               "than half the 45 degrees between two headings: robot.turn_tolerance must be < "
               f"{math.pi / 8:.4g} rad, not {robot.turn_tolerance:g}")
    if robot.drive_tolerance >= robot.step > 0.0:
        yield (("robot.drive_tolerance", "robot.step"), "a drive would end before it began: "
               f"robot.drive_tolerance must be < robot.step ({robot.step:g} m), not "
               f"{robot.drive_tolerance:g}")
    if min(robot.step, robot.time_step, robot.max_speed) <= 0.0:
        return
    if robot.max_speed * robot.time_step >= robot.step:
        yield (("robot.time_step", "robot.max_speed", "robot.step"), "one physics step at top "
               f"speed would carry the robot {robot.max_speed * robot.time_step:g} m, a whole "
               f"step ({robot.step:g} m) or more: robot.time_step must be < "
               f"{robot.step / robot.max_speed:g} s")
    if robot.max_turn_rate * robot.time_step >= math.pi / 4:
        yield (("robot.time_step", "robot.max_turn_rate"), "one physics step at the top turn "
               f"rate would turn the robot {robot.max_turn_rate * robot.time_step:g} rad, 45 "
               f"degrees or more: robot.time_step must be < "
               f"{math.pi / 4 / robot.max_turn_rate:g} s")
    if robot.action_timeout <= robot.step / robot.max_speed:
        yield (("robot.action_timeout", "robot.step", "robot.max_speed"), "an action is cut "
               f"off before the robot can drive one step: robot.action_timeout must exceed "
               f"step / max_speed = {robot.step / robot.max_speed:g} s, not "
               f"{robot.action_timeout:g}")
