"""The configuration schema: every section and key, with its default, bounds and meaning.

Every default lives here, and only here: the docs' configuration keys page
(reference/config.md) is generated from these ``param`` fields (tools/docs_reference.py).

A config file is TOML, a table per section below (``[learning]``, ...; a study's own section
for its command only, pcnav.config.loading). Every key is optional; unknown keys, wrong types
and values out of range are errors naming the file and the key. Units: m, rad, actions, events.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

from pcnav.config.strategies import STRATEGIES, STRATEGIES_DOC

STEP_SLACK = 1.5
"""The longest step between two updates of a trial's path matrix, in robot steps (a
dynamic move may overshoot its step, a localizer's correction lengthen it): a fixed
constant, which scan_match.max_correction must respect."""


def param(default: Any, doc: str, *, min: float | None = None, max: float | None = None):
    """A config field with its documentation and (optional) inclusive bounds."""
    meta = {"doc": doc, "min": min, "max": max}
    if isinstance(default, list):
        return field(default_factory=lambda: list(default), metadata=meta)
    return field(default=default, metadata=meta)


@dataclass(frozen=True)
class WorldConfig:
    """The paper's arena and maze recipe (docs/model.md section 1), used by the generator."""

    arena: tuple[float, float, float, float] = param(
        (-1.1, 1.1, -1.5, 1.5), "arena bounds xmin, xmax, ymin, ymax (m)", min=-1e6, max=1e6)
    starts: tuple[tuple[float, float], ...] = param(
        ((1.0, -1.4), (-1.0, -1.4), (-1.0, 0.1), (1.0, 0.1)), "start positions 1-4 (m)",
        min=-1e6, max=1e6)
    goal: tuple[float, float] = param((0.5, 1.0), "goal position (m)", min=-1e6, max=1e6)
    goal_radius: float = param(0.10, "goal reached within this distance (m)", min=0.0,
                               max=1e6)
    wall_length: float = param(0.25, "length of each generated interior wall (m)", min=0.0,
                               max=1e6)
    wall_gap: float = param(0.10, "minimum distance between generated walls (m)", min=0.0,
                            max=1e6)
    wall_thickness: float = param(0.01, "thickness of the wall boxes in PyBullet (m)",
                                  min=0.0, max=1e6)
    planner_nodes: int = param(
        1_500_000, "the planner (A* for the optimal actions) gives up on a start after "
        "expanding this many lattice nodes (~100 bytes per node stored, some 1.6 stored per "
        "node expanded, in arrays grown by doubling: under 500 MB at this limit; the 9 x 9 m "
        "maze of benchmarks/planner.py peaks at 50 MB)", min=1)


@dataclass(frozen=True)
class PlaceCellConfig:
    """Place-cell layout and activation (docs/model.md section 2)."""

    layout: str = param("uniform", "'uniform' (grid below) or a CSV file of x,y,r")
    columns: int = param(0, "uniform grid: cells along x, the arena's sides included; 0: as "
                         "many as keep spacing (20 over the paper's 2.2 m)", min=0)
    rows: int = param(0, "uniform grid: cells along y; 0: as many as keep spacing (28 over "
                      "the paper's 3.0 m)", min=0)
    spacing: tuple[float, float] = param(
        (2.2 / 19, 3.0 / 27), "uniform grid: distance between neighbouring centres along x "
        "and y that columns = 0 and rows = 0 keep at any arena size (m): the paper's 20 x 28 "
        "grid over 2.2 m x 3.0 m, 0.1158 m x 0.1111 m", min=0.0)
    radius: float = param(0.16, "uniform grid: field radius of every cell (m)", min=0.0)
    alpha: float = param(0.001, "unnormalised activation at the field border", min=0.0, max=1.0)
    fields: Literal["disc", "line_of_sight", "footprint"] = param(
        "disc", "'disc': a field covers its whole disc, through walls too (the paper); "
        "'line_of_sight': a cell is silent wherever a wall of the map stands between its "
        "centre and the robot, so no value or preference reaches through a wall (a cell "
        "centred inside a wall is never active); 'footprint': line of sight that also sees "
        "every gap narrower than the body's footprint (2 x (body_radius + side_margin)), "
        "between two walls or a wall and the arena's side, as a wall across it, so no "
        "field reaches across a gap the body cannot pass (for the point robot, 'line_of_sight')")


@dataclass(frozen=True)
class LearningConfig:
    """Actor-critic and online learning (docs/model.md sections 3-4)."""

    gamma: float = param(0.95, "discount factor", min=0.0, max=1.0)
    alpha_v: float = param(0.4, "critic learning rate", min=0.0)
    alpha_q: float = param(0.4, "actor learning rate", min=0.0)
    actor_rule: Literal["td", "policy-gradient"] = param(
        "td", "'td': Q_ia += alpha_Q delta P_i; 'policy-gradient': the authors' (e_a - pi)")
    momentum: bool = param(True, "bias the policy toward repeating the previous action")
    momentum_same: float = param(0.83, "momentum weight of the previous heading", min=0.0)
    momentum_adjacent: float = param(0.06, "momentum weight of each heading at +-45 deg", min=0.0)
    momentum_other: float = param(0.01, "momentum weight of each of the other five", min=0.0)
    familiarity: bool = param(False, "after replay, divide the online preferences by 1 + F(s), "
                              "F(s) = sum_i P_i(s) n_i, n_i cell i's activation summed over the "
                              "episode so far (pcnav.core.actor_critic.Familiarity)")
    inhibitor: Literal["centre-line", "footprint"] = param(
        "centre-line", "obstacle inhibitor O_ij of the path matrix: 'centre-line' cuts pairs "
        "whose centre-to-centre segment crosses a wall (the paper's); 'footprint' also cuts pairs "
        "whose segment passes closer to an interior wall than the robot's footprint radius "
        "plus half a wall thickness, so replay teaches no move the body cannot make "
        "('johnson-redish' has no inhibitor at all)")


ReplayStrategy = Literal[tuple(STRATEGIES)]  # pcnav.config.strategies


@dataclass(frozen=True)
class ReplayConfig:
    """Offline learning between episodes (docs/model.md sections 4-5)."""

    strategy: ReplayStrategy = param(
        "path-matrix", f"how replay events are produced: {STRATEGIES_DOC}")
    threshold: float = param(1e-4, "T: only connections c_ij > T are replayed")
    max_sequence_events: int = param(1000, "a replay sequence ends after this many events", min=1)
    transition: Literal["centres", "one-step"] = param(
        "centres", "next state of a replayed pair i -> j: 'centres' the centre of j (the paper); "
        "'one-step' the point one robot step from p_i along the action (authors' simulator)")
    actor_bound: float = param(
        0.0, "replay keeps the actor weights it changes within [-b, b] (bounded preferences), "
        "by bound_rule; 0: unbounded (the paper)", min=0.0)
    bound_rule: Literal["clip", "shift"] = param(
        "clip", "how actor_bound keeps a replayed weight within [-b, b]: 'clip' it; 'shift': "
        "a weight above b lowers its cell's whole row by the excess (the actions' order kept)")
    free_actions: bool = param(False, "path-matrix replay: an event whose action is blocked at "
                               "its cell's centre (the robot's own mask) teaches the critic only")
    follow_policy: bool = param(
        False, "path-matrix replay: draw j with probability exp(c_ij + Q_a(p_i)) over i's "
        "connections, the actor's preference at p_i for the pair's action added to its "
        "strength, so that replay evaluates and improves the policy learnt so far; false: "
        "exp(c_ij) (the paper)")
    buffer_size: int = param(100_000, "'experience': transitions kept, oldest dropped", min=1)
    priority_threshold: float = param(
        1e-6, "'prioritized': pairs with |delta| <= this leave the queue", min=0.0)
    strategies: list[ReplayStrategy] = param(
        [], "strategies 'pcnav budget-curve' compares; 'pcnav run' uses 'strategy' only")


@dataclass(frozen=True)
class RobotConfig:
    """The robot, its motion and its action-validity rule (docs/model.md section 8)."""

    motion: Literal["kinematic", "dynamic"] = param(
        "kinematic", "'kinematic': moves of exactly one step; 'dynamic': wheels and odometry")
    shape: Literal["point", "body"] = param(
        "point", "'point': the paper's point robot; 'body': pcnav's differential-drive body")
    step: float = param(0.08, "distance of one action (m)", min=0.0)
    body_radius: float = param(0.05, "radius of the robot body's footprint (m)", min=0.0)
    margin: float = param(0.02, "free distance kept beyond the step and the body (m)", min=0.0)
    side_margin: float = param(0.02, "'body': free distance kept beside the body along a move "
                               "(m): the mask's corridor is +-(body_radius + side_margin)", min=0.0)
    footprint_rays: int = param(
        15, "'body': parallel rays per heading, spread over the corridor; 15 keeps them at "
        "most 10 mm apart, no wider than a wall, so no wall end slips between them", min=2)
    # Sensing and the scene (the robot's dimensions and masses live in its URDF, robots/).
    ray_range: float = param(0.25, "length of the mask's rays; farther walls read so (m)", min=0.0)
    sensor_height: float = param(0.03, "height of the mask's rays above the floor (m)", min=0.0)
    wall_height: float = param(0.10, "height of the wall boxes in PyBullet (m)", min=0.0)
    point_radius: float = param(
        0.001, "kinematic point robot: radius of the sphere that counts wall contacts (m)",
        min=0.0)
    point_sweep: bool = param(
        False, "point robot: the mask checks the sphere's whole width along a move (rays "
        "at 0 and +-point_radius), so no move ends against the end of a wall that the "
        "centre line passes; false: the centre line alone (the paper's point, which grazes "
        "a wall's end in about 1 episode of 300)")
    # Dynamic motion: wheel velocity control closed on odometry (docs/model.md section 8).
    time_step: float = param(
        1 / 60, "physics time step = control period (s); at 1/60 with the settings below the "
        "wheels slip ~0.03 deg of heading per action, as at 1/240 with Bullet's defaults, in "
        "a quarter of the steps", min=0.0)
    solver_iterations: int = param(
        80, "PyBullet constraint-solver iterations per step (at 1/60 s: 30 let the wheels slip "
        "2x more, 100 ~0.8x), which odometry cannot see", min=1)
    constraint_solver: Literal["dantzig", "sequential-impulse"] = param(
        "dantzig", "PyBullet's constraint solver: 'dantzig' (Bullet's MLCP solver with "
        "Dantzig's pivoting method) or 'sequential-impulse' (Bullet's default; at 1/240 s "
        "and 30 iterations its wheels slip 3x more)")
    contact_breaking_threshold: float = param(
        0.002, "Bullet keeps a contact point until the bodies move this far apart at it (m); "
        "Bullet's 0.02 keeps up to 4 stale points under a rolling wheel, whose friction "
        "fights the wheel's own; one setting for all clients of a process", min=0.0)
    wheel_torque: float = param(0.05, "torque limit of each wheel's velocity motor (N m)", min=0.0)
    max_speed: float = param(0.4, "top forward speed while driving (m/s)", min=0.0)
    max_acceleration: float = param(3.0, "forward acceleration and braking limit (m/s^2)", min=0.0)
    max_turn_rate: float = param(12.0, "top turn rate (rad/s)", min=0.0)
    max_turn_acceleration: float = param(
        120.0, "turn acceleration and braking limit (rad/s^2); the wheels then push 1.3 N "
        "each, half what their friction holds (forward, 3 m/s^2 is half of what tips the "
        "body onto its back)", min=0.0)
    heading_gain: float = param(10.0, "while driving: turn rate per radian of heading error (1/s)",
                                min=0.0)
    turn_tolerance: float = param(0.005, "turning ends within this odometric heading error (rad)",
                                  min=0.0)
    drive_tolerance: float = param(0.0002, "driving ends this near the odometric step (m)", min=0.0)
    stop_speed: float = param(0.1, "stopped when both wheels turn slower than this (rad/s)",
                              min=0.0)
    action_timeout: float = param(5.0, "an action is cut off after this simulated time (s)",
                                  min=0.0)
    contact_margin: float = param(
        0.05, "dynamic: an action reads wall contacts from the walls within body_radius + "
        "its distance + this of its start (m); the body cannot reach the others", min=0.0)
    # Odometry noise (dynamic motion only; the kinematic robot refuses it). 0: none.
    wheel_slip: float = param(
        0.0, "dynamic: relative std of each wheel's slip, drawn per wheel once per action: "
        "the wheel's ground speed is (1 + e) times its commanded speed, e ~ N(0, wheel_slip) "
        "(1 + e kept in [0.5, 1.5]), while its encoder still reports the commanded rotation, "
        "so odometry cannot see it", min=0.0, max=0.25)
    encoder_noise: float = param(
        0.0, "dynamic: relative std of the Gaussian error on each wheel's measured angle "
        "increment, drawn per wheel at every physics step (independent steps: the error of "
        "one action's rotation shrinks as 1/sqrt(its steps))", min=0.0, max=1.0)
    localization: Literal["odometry", "scan_match", "true_pose"] = param(
        "odometry", "dynamic: where the pose the robot decides with comes from: 'odometry' "
        "(dead reckoning alone), 'scan_match' (odometry corrected once per action by matching "
        "a [scanner] scan against the world file's walls, [scan_match]), 'true_pose' (a "
        "perfect once-per-action fix from the simulator: a ceiling for studies, no robot has "
        "it)")
    localizations: list[Literal["odometry", "scan_match", "true_pose"]] = param(
        [], "localizations a noise sweep compares at every level (pcnav.studies.noise_sweep; "
        "empty: localization alone); 'pcnav run' uses 'localization' only")
    noise_levels: list[float] = param(
        [], "levels a noise sweep runs (pcnav.studies.noise_sweep), each setting both "
        "wheel_slip and encoder_noise; 'pcnav run' uses those two only", min=0.0, max=0.25)


@dataclass(frozen=True)
class ScannerConfig:
    """The robot's 2D range scanner (a small lidar), mounted where the URDF's sensor frame
    says; read by robot.localization = 'scan_match' (docs/model.md section 8.6)."""

    beams: int = param(180, "beams per scan, spread evenly over field_of_view", min=8)
    field_of_view: float = param(360.0, "angle the beams span, centred ahead (degrees)",
                                 min=1.0, max=360.0)
    max_range: float = param(3.0, "a beam that meets no wall within this reads no return (m)",
                             min=0.0)
    range_noise: float = param(0.01, "std of the Gaussian error on each range (m)", min=0.0)
    dropout: float = param(0.01, "probability that a beam returns nothing", min=0.0, max=0.9)


@dataclass(frozen=True)
class ScanMatchConfig:
    """The scan matcher: Gauss-Newton point-to-segment matching of a scan against the map
    (the world file's walls), started from the odometric prediction (docs/model.md
    section 8.6)."""

    iterations: int = param(12, "Gauss-Newton iterations per match at most", min=1)
    inlier_distance: float = param(
        0.05, "a scan point farther than this from every mapped wall is an outlier (m); the "
              "first iterations allow four times as much", min=0.0)
    min_inlier_share: float = param(
        0.7, "gate: a match is accepted only if this share of the returns are inliers",
        min=0.0, max=1.0)
    max_residual: float = param(
        0.03, "gate: a match is accepted only if its inliers' RMS distance to the map is at "
              "most this (m)", min=0.0)
    heading_search: float = param(
        30.0, "a match the gate refuses is tried again from the predicted heading turned by "
              "+-10, +-20, ... degrees up to this (an in-place turn can slip by tens of "
              "degrees), nearest first, until one is accepted (0: no retries)", min=0.0,
        max=180.0)
    max_correction: float = param(
        0.04, "an accepted match moves the believed position at most this far per action "
              "(m); a larger correction is spread over the next actions, so a believed step "
              "stays within the path matrix's reach (step x 1.5)", min=0.0)
    prior_position: float = param(
        0.02, "std of the odometric prediction's position (m): weighs the prior against the "
              "scan, so a corridor that fixes one direction only keeps odometry along it",
        min=0.0)
    prior_heading: float = param(
        0.2, "std of the odometric prediction's heading (rad): an in-place turn slips by "
             "degrees (~6 at 5 % wheel slip), which the scan, not the prior, should fix",
        min=0.0)


PAPER_PLACE_CELLS = 560
"""The paper's place cells (its 20 x 28 grid over 2.2 m x 3.0 m): what a listed budget
buys with protocol.budget_scale = 'place_cells'."""


@dataclass(frozen=True)
class ProtocolConfig:
    """Trials, episodes and budgets (docs/model.md section 6)."""

    kind: Literal["trials", "detours"] = param(
        "trials", "'trials': the paper's protocol (sec. 6); 'detours': the Fig. 4 experiment")
    worlds: list[str] = param(
        ["worlds/M000.toml", "worlds/M104.toml", "worlds/M204.toml"],
        "world files (pcnav TOML or the authors' XML), relative to the config file")
    budgets: list[int] = param([0, 16_000_000], "replay events between two episodes", min=0)
    trials: int = param(50, "trials per world and budget", min=1)
    max_actions: int = param(4000, "an episode is capped after this many actions (with "
                             "cap_per_optimum > 0: at least this many)", min=1)
    cap_per_optimum: float = param(
        0.0, "0: every episode is capped at max_actions (the paper's fixed cap); > 0 (at "
        "least 1): an episode from a start whose optimum is M actions is capped at "
        "max(max_actions, ceil(cap_per_optimum x M)), so the cap follows the world", min=0.0,
        max=1e6)
    budget_scale: Literal["fixed", "place_cells"] = param(
        "fixed", "'fixed': every world replays the budgets as listed (the paper's); "
        "'place_cells': a listed budget is what the paper's 560 place cells get, and a "
        "world's budget is it x (its place cells / 560), rounded to whole events (a 4.4 m x "
        "6.0 m arena of 2,145 cells replays 61,285,714 events for 16e6); trials are planned, "
        "seeded, stored and reported with the world's budget. 'pcnav run --budget' sets "
        "'fixed'")
    explore_patience: int = param(
        0, "0: a trial begins with episode 1 (the paper's); K > 0: before episode 1 the robot "
        "walks from start 1 with no goal, learning only its path matrix (and experience "
        "buffer): the exploration walk, which ends once K actions pass in which no place "
        "cell fires for the first time, or after 100 actions per place cell", min=0)
    explore_scale: Literal["fixed", "place_cells"] = param(
        "fixed", "'fixed': the exploration walk waits explore_patience actions for a new "
        "place cell on every world; 'place_cells': explore_patience is what the paper's 560 "
        "place cells get, and a world's walk waits explore_patience x its place cells / 560, "
        "rounded (11,491 for 3000 on a 4.4 m x 6.0 m arena of 2,145 cells), so that it "
        "finds the doors of a large world's rooms as of a small one's")
    seed: int = param(0, "experiment seed; each trial's seed derives from it", min=0)


@dataclass(frozen=True)
class DetoursConfig:
    """The path-matrix property experiment (docs/model.md section 7, the paper's Fig. 4).

    The robot walks, in steps of robot.step, from a start straight toward the goal; at a
    fraction of the way (the detour cell) it takes a detour that comes back to
    the same point (a loop, or an out-and-back deviation to the side), then walks
    on to the goal. Only the first world of ``[protocol].worlds`` is used.
    """

    start: int = param(1, "which start the scripted paths leave from (1-based)", min=1)
    detour_at: float = param(0.4, "where the detour begins, as a fraction of the route",
                             min=0.0, max=1.0)
    loop_radius: float = param(0.2, "radius of the loop detour (m)", min=0.0)
    deviation: float = param(0.4, "length of the out-and-back deviation to the side (m)",
                             min=0.0)
    tolerance_deg: float = param(45.0, "the property holds within this angle (degrees)",
                                 min=0.0, max=180.0)
