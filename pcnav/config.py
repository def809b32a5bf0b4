"""Typed configuration: every default (docs/model.md section 10) lives here, and only here.

A config file is TOML, a table per section below (``[learning]``, ...; a study's own section of
:data:`STUDY_SECTIONS` for its command only). Every key is optional; unknown keys, wrong types
and values out of range are errors naming the file and the key. Units: m, rad, actions, events.
"""

from __future__ import annotations

import dataclasses
import json
import math
import reprlib
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from pcnav.bundled import config_file, world_file
from pcnav.errors import ConfigError
from pcnav.files import tomllib

STUDY_SECTIONS = {"rl": "pcnav compare-rl"}  # section -> the command that reads and checks it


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
        (-1.1, 1.1, -1.5, 1.5), "arena bounds xmin, xmax, ymin, ymax (m)")
    starts: tuple[tuple[float, float], ...] = param(
        ((1.0, -1.4), (-1.0, -1.4), (-1.0, 0.1), (1.0, 0.1)), "start positions 1-4 (m)")
    goal: tuple[float, float] = param((0.5, 1.0), "goal position (m)")
    goal_radius: float = param(0.10, "goal reached within this distance (m)", min=0.0)
    wall_length: float = param(0.25, "length of each generated interior wall (m)", min=0.0)
    wall_gap: float = param(0.10, "minimum distance between generated walls (m)", min=0.0)
    wall_thickness: float = param(0.01, "thickness of the wall boxes in PyBullet (m)", min=0.0)


@dataclass(frozen=True)
class PlaceCellConfig:
    """Place-cell layout and activation (docs/model.md section 2)."""

    layout: str = param("uniform", "'uniform' (grid below) or a CSV file of x,y,r")
    columns: int = param(20, "uniform grid: cells along x", min=1)
    rows: int = param(28, "uniform grid: cells along y", min=1)
    radius: float = param(0.16, "uniform grid: field radius of every cell (m)", min=0.0)
    alpha: float = param(0.001, "unnormalised activation at the field border", min=0.0, max=1.0)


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


ReplayStrategy = Literal["path-matrix", "none", "max-connection", "johnson-redish", "experience",
                         "prioritized"]


@dataclass(frozen=True)
class ReplayConfig:
    """Offline learning between episodes (docs/model.md sections 4-5)."""

    strategy: ReplayStrategy = param(
        "path-matrix", "how replay events are produced: 'path-matrix' (the paper: softmax "
        "over c_ij), 'none', 'max-connection' (always the strongest c_ij), 'johnson-redish' "
        "(path matrix learned with P'_i(t+1), no inhibitor), 'experience' (online transitions "
        "drawn uniformly from a buffer), 'prioritized' (prioritised sweeping over the path "
        "matrix's pairs, largest |delta| first)")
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
    noise_levels: list[float] = param(
        [], "levels a noise sweep runs (pcnav.studies.noise_sweep), each setting both "
        "wheel_slip and encoder_noise; 'pcnav run' uses those two only", min=0.0, max=0.25)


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
    max_actions: int = param(4000, "an episode is capped after this many actions", min=1)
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


@dataclass(frozen=True)
class Config:
    """A whole experiment."""

    world: WorldConfig = field(default_factory=WorldConfig)
    place_cells: PlaceCellConfig = field(default_factory=PlaceCellConfig)
    learning: LearningConfig = field(default_factory=LearningConfig)
    replay: ReplayConfig = field(default_factory=ReplayConfig)
    robot: RobotConfig = field(default_factory=RobotConfig)
    protocol: ProtocolConfig = field(default_factory=ProtocolConfig)
    detours: DetoursConfig = field(default_factory=DetoursConfig)

    def to_dict(self) -> dict[str, Any]:
        """Plain, JSON-ready nested dict (tuples become lists)."""
        return json.loads(json.dumps(dataclasses.asdict(self)))

    def replace(self, section: str, **values: Any) -> Config:
        """A copy with some keys of one section changed (checked like a file)."""
        data = self.to_dict()
        data[section].update(values)
        return from_dict(data, "<replace>")


def _coerce(value: Any, hint: Any, where: str) -> Any:
    """Check ``value`` against the type ``hint``; return it in canonical form."""
    origin = typing.get_origin(hint)
    if origin is Literal:
        choices = typing.get_args(hint)
        if value not in choices:
            raise ConfigError(f"{where}: must be one of {', '.join(map(repr, choices))}, "
                              f"not {reprlib.repr(value)}")
        return value
    if origin in (tuple, list):
        if not isinstance(value, list | tuple):
            raise ConfigError(f"{where}: must be a list, not {type(value).__name__}")
        args = typing.get_args(hint)
        if origin is list:
            return [_coerce(v, args[0], f"{where}[{i}]") for i, v in enumerate(value)]
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_coerce(v, args[0], f"{where}[{i}]") for i, v in enumerate(value))
        if len(value) != len(args):
            raise ConfigError(f"{where}: must have {len(args)} items, not {len(value)}")
        pairs = enumerate(zip(value, args, strict=True))
        return tuple(_coerce(v, a, f"{where}[{i}]") for i, (v, a) in pairs)
    if hint is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{where}: must be true or false, not {reprlib.repr(value)}")
        return value
    if hint is int:
        if isinstance(value, float) and value.is_integer():
            value = int(value)  # lets budgets be written 16e6
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where}: must be an integer, not {reprlib.repr(value)}")
        return value
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(f"{where}: must be a number, not {reprlib.repr(value)}")
        if isinstance(value, int) and value.bit_length() > 1024 or not math.isfinite(value):
            raise ConfigError(f"{where}: must be finite, not {reprlib.repr(value)}")
        return float(value)
    if hint is str:
        if not isinstance(value, str):
            raise ConfigError(f"{where}: must be a string, not {reprlib.repr(value)}")
        return value
    raise TypeError(f"unsupported config type {hint!r} at {where}")  # a bug, not bad input


def _check_bounds(value: Any, meta: typing.Mapping[str, Any], where: str) -> None:
    lo, hi = meta.get("min"), meta.get("max")
    for v in value if isinstance(value, list | tuple) else (value,):
        if isinstance(v, int | float) and not isinstance(v, bool):
            if lo is not None and v < lo:
                raise ConfigError(f"{where}: must be >= {lo}, not {reprlib.repr(v)}")
            if hi is not None and v > hi:
                raise ConfigError(f"{where}: must be <= {hi}, not {reprlib.repr(v)}")


def section_from_dict(cls: type, data: Any, where: str) -> Any:
    if not isinstance(data, dict):
        raise ConfigError(f"{where}: must be a table, not {type(data).__name__}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ConfigError(f"{where}.{unknown[0]}: unknown key (known: {', '.join(fields)})")
    values = {}
    for name, value in data.items():
        key = f"{where}.{name}"
        values[name] = _coerce(value, hints[name], key)
        _check_bounds(values[name], fields[name].metadata, key)
    return cls(**values)


def from_dict(data: dict[str, Any], source: str = "<config>",
              origins: typing.Mapping[str, str] | None = None, study: str | None = None) -> Config:
    """Build a Config from nested dicts and check the rules between its keys (pcnav.rules);
    errors are prefixed by ``source`` and by the ``origins`` (``section.key`` -> the
    command-line text that set it) of the keys they name. study: the STUDY_SECTIONS section
    the caller reads itself (skipped; any other is an error)."""
    sections = {f.name: f for f in dataclasses.fields(Config)}
    unknown = sorted(set(data) - set(sections) - {study})
    if unknown:
        reader = STUDY_SECTIONS.get(unknown[0])
        raise ConfigError(f"{source}: " + (f"[{unknown[0]}] is read by {reader} only" if reader
                          else f"unknown section [{unknown[0]}] (known: {', '.join(sections)})"))
    hints, built = typing.get_type_hints(Config), {}
    for name, value in ((k, v) for k, v in data.items() if k != study):
        try:
            built[name] = section_from_dict(hints[name], value, name)
        except ConfigError as err:
            raise ConfigError(f"{source}: {err}") from None
    from pcnav.rules import check_rules  # the rules read Config's sections
    check_rules(cfg := Config(**built), source, origins or {})
    return cfg


def parse_override(text: str) -> tuple[str, str, Any]:
    """Parse ``section.key=value`` (value as a TOML literal, else a bare string)."""
    key, sep, raw = text.partition("=")
    section, dot, name = key.strip().partition(".")
    if not sep or not dot or not section or not name:
        raise ConfigError(f"--set {text!r}: expected section.key=value")
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except (tomllib.TOMLDecodeError, RecursionError):  # not TOML, or nested too deeply
        value = raw.strip()
    return section, name, value


def load_config(path: str | Path | None, overrides: typing.Iterable[str | tuple] = (),
                study: str | None = None) -> Config:
    """Read a TOML experiment config (None: all defaults) and apply ``overrides`` in order:
    ``--set`` texts ``section.key=value``, or (section, key, value[, flag]) tuples of values
    a command line flag has already parsed (flag: e.g. ``--motion dynamic``, named by
    errors), checked like values in the file. study: as in from_dict.

    ``path`` may name a bundled config (``table1``, pcnav.bundled). Relative world paths
    in ``[protocol].worlds`` are resolved against the config file's folder, so a config
    runs the same from any working directory; a name that is no file there is a bundled
    world's (``M104``).
    """
    data: dict[str, Any] = {}
    source = "<defaults>"
    origins: dict[str, str] = {}
    if path is not None:
        path = config_file(path)
        source = str(path)
        try:
            data = tomllib.loads(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise ConfigError(f"{path}: no such file, nor a bundled config (pcnav list)") from None
        except (OSError, UnicodeDecodeError) as err:
            raise ConfigError(f"{path}: cannot read ({err})") from None
        except (tomllib.TOMLDecodeError, RecursionError) as err:  # (too deeply nested)
            raise ConfigError(f"{path}: not valid TOML ({err})") from None
        worlds = data.get("protocol", {}).get("worlds") if isinstance(
            data.get("protocol"), dict) else None
        if isinstance(worlds, list):
            data["protocol"]["worlds"] = [
                str(world_file(w, path.parent).resolve()) if isinstance(w, str) else w
                for w in worlds]
    for override in overrides:
        if isinstance(override, str):
            section, name, value = parse_override(override)
            origins[f"{section}.{name}"] = f"--set {override}"
        else:
            section, name, value, *flag = override
            origins[f"{section}.{name}"] = flag[0] if flag else f"{section}.{name} of a flag"
        if not isinstance(data.setdefault(section, {}), dict):
            raise ConfigError(f"--set {section}.{name}: [{section}] is not a table")
        data[section][name] = value
    return from_dict(data, source, origins, study)

