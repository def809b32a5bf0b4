"""What a trial leaves behind: its episodes and replay phases (``TrialResult``), and
episodes.csv, the table of every episode of a sweep; and a run folder's config.toml."""

from __future__ import annotations

import csv
import dataclasses
import json
from collections.abc import Iterable
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from pcnav.config import Config
from pcnav.files import atomic_path

STORED_COLUMNS = ("world", "budget", "trial", "episode", "start", "actions", "optimal_actions",
                  "extra_step_ratio", "reached_goal", "capped", "contacts", "seconds")
"""The scalar columns of an episode as the result store keeps them, in order."""
EPISODE_COLUMNS = (*STORED_COLUMNS, "pose_error", "max_pose_error")
"""The columns of episodes.csv, in order: the stored ones, then the pose errors, which
the trajectories give (:func:`pose_errors`)."""


def pose_errors(true_xy: np.ndarray, odometry_xy: np.ndarray) -> tuple[float, float]:
    """(at the end, largest) distance between the believed and the true position over an
    episode's trajectories (actions + 1, 2), m."""
    gap = np.hypot(*(np.asarray(true_xy, dtype=float) - np.asarray(odometry_xy, dtype=float)).T)
    return float(gap[-1]), float(gap.max())


@dataclass
class EpisodeRecord:
    """One online episode. Trajectories are (actions + 1, 2) arrays in metres: ``true_xy``
    where the robot was, ``odometry_xy`` where it believed it was (its odometry, as its
    localizer corrected it, if any)."""

    world: str
    budget: int
    trial: int
    episode: int
    start: int
    actions: int
    optimal_actions: int
    extra_step_ratio: float
    reached_goal: bool
    capped: bool
    contacts: int
    seconds: float
    true_xy: np.ndarray = field(repr=False)
    odometry_xy: np.ndarray = field(repr=False)

    def row(self) -> dict:
        """The scalar columns (EPISODE_COLUMNS), for tables and CSV."""
        row = {k: v for k, v in asdict(self).items() if k not in ("true_xy", "odometry_xy")}
        row["pose_error"], row["max_pose_error"] = pose_errors(self.true_xy, self.odometry_xy)
        return row


@dataclass
class TrialResult:
    """A whole trial: its episodes, its replay phases and a snapshot after episode 1.

    The snapshot (taken after episode 1 and the replay phase that follows it) holds
    the value map ``value`` (N,), the greedy action per cell ``greedy`` (N,), and the
    path matrix's strongest outgoing connection per cell ``strongest`` (N,) (-1: none)
    with its strength ``strength`` (N,). Beside it, the learner as each episode began:
    ``value_per_episode`` and ``greedy_per_episode`` (episodes, N), for animations.
    """

    world: str
    budget: int
    trial: int
    seed: int
    episodes: list[EpisodeRecord]
    replays: list[dict]
    online_seconds: float
    replay_seconds: float
    snapshot: dict[str, np.ndarray] = field(repr=False)


def write_episodes_csv(rows: Iterable[dict], path: str | Path) -> Path:
    """Write episode rows to CSV (booleans as 0/1, floats in full precision)."""
    path = Path(path)
    with atomic_path(path) as tmp, tmp.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle, lineterminator="\n")
        writer.writerow(EPISODE_COLUMNS)
        for row in rows:
            writer.writerow([int(v) if isinstance(v, bool) else repr(v) if isinstance(v, float)
                             else v for v in (row[c] for c in EPISODE_COLUMNS)])
    return path


def write_run_config(cfg: Config, folder: str | Path) -> Path:
    """Write ``folder/config.toml``, the resolved config of a run (what ``pcnav config``
    prints), whole or not at all; returns its path."""
    path = Path(folder) / "config.toml"
    with atomic_path(path) as tmp:
        tmp.write_text(to_toml(cfg), encoding="utf-8")
    return path


def to_toml(cfg: Config | None = None, studies: dict | None = None) -> str:
    """``cfg`` (default: all defaults) as a TOML config file, each key with its meaning;
    then ``studies``' sections (name -> the section's dataclass, e.g. compare-rl's [rl])."""
    cfg = cfg or Config()
    sections = [(f.name, getattr(cfg, f.name)) for f in dataclasses.fields(Config)]
    lines = []
    for name, section in sections + list((studies or {}).items()):
        lines.append(f"[{name}]  # {type(section).__doc__.strip().splitlines()[0]}")
        values = json.loads(json.dumps(dataclasses.asdict(section)))
        for f in dataclasses.fields(section):
            lines.append(f"{f.name} = {json.dumps(values[f.name])}  # {f.metadata['doc']}")
        lines.append("")
    return "\n".join(lines)
