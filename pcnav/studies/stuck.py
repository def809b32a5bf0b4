"""Why robots get stuck after replay (``pcnav stuck``).

:func:`learner_before_episode` reruns one stored trial (same seeds, same code path as
``Session.run_trial``) up to the start of one episode, and checks the rerun against
the stored episodes, so the learner it returns is the one that episode ran with.
:func:`stuck_figure` draws a capped episode: its trajectory, the positions it
visited most, and the greedy action of every place cell around them (the argmax of
the actor's preferences at the cell centre), which shows the cells whose greedy
actions point at each other. :func:`load_stuck_case` finds a stored capped episode
in a results folder of ``pcnav run`` (``pcnav stuck``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from pcnav.core.actor_critic import ActorCritic
from pcnav.core.path_matrix import PathMatrix
from pcnav.errors import PcnavError
from pcnav.experiment.results import open_stored_trial
from pcnav.experiment.trial import Session, TrialRun
from pcnav.geometry import HEADINGS
from pcnav.report.plots import new_axes, plot_world
from pcnav.report.tables import format_budget


@dataclass
class EpisodeStart:
    """The learner and path matrix at the start of ``episode`` (1-based) of a trial."""

    learner: ActorCritic
    path_matrix: PathMatrix
    episode: int
    record: dict  # what run_episode returned for that episode (run once more)


def learner_before_episode(session: Session, world_path: str, budget: int, trial: int,
                           episode: int, stored_actions: list[int] | None = None) -> EpisodeStart:
    """Rerun a trial up to ``episode``, run that episode too, and return the learner as it
    was before it. stored_actions: the stored actions per episode, checked against the
    rerun (a ValueError if they differ: the trial is not reproducible with this code)."""
    run = TrialRun(session, world_path, budget, trial)
    learner, world = run.learner, run.world
    if not 1 <= episode <= len(world.starts):
        raise ValueError(f"episode {episode}: a trial has episodes 1-{len(world.starts)}")

    def rerun(k: int) -> dict:
        record = run.episode(k)
        if stored_actions is not None and record["actions"] != stored_actions[k]:
            raise ValueError(f"{world.name} RB={budget} trial {trial} episode {k + 1}: rerun "
                             f"took {record['actions']} actions, stored {stored_actions[k]}")
        return record

    for k in range(episode - 1):
        rerun(k)
        run.replay()
    before = (learner.V.copy(), learner.Q.copy())
    record = rerun(episode - 1)
    learner.V, learner.Q = before
    return EpisodeStart(learner, run.path_matrix, episode, record)


class StuckCaseError(PcnavError):
    """A results folder, trial or episode that is not a stored capped episode."""


@dataclass
class StuckCase:
    """A stored capped episode, rerun: what :func:`stuck_figure` draws."""

    session: Session
    world_path: str
    budget: int
    trial: int
    start: EpisodeStart


def load_stuck_case(folder: str | Path, world: str, budget: int, trial: int,
                    episode: int) -> StuckCase:
    """Read a trial from ``folder/results.sqlite``, check that ``episode`` (1-based) hit
    the step cap, and rerun the trial with its stored config up to that episode.

    Raises StoredTrialError or StuckCaseError (one line) for a missing store, an unknown
    world, budget, trial or episode, an episode that reached the goal, or a rerun that
    differs from what is stored (results of other code).
    """
    stored = open_stored_trial(folder, trial, world=world, budget=budget)
    episodes = stored.result.episodes
    name = f"{world} RB={format_budget(budget)} trial {trial}"
    if not 1 <= episode <= len(episodes):
        raise StuckCaseError(f"--episode {episode}: {name} has episodes 1-{len(episodes)}")
    record = episodes[episode - 1]
    if not record.capped:
        raise StuckCaseError(f"{name} episode {episode} reached the goal in {record.actions} "
                             "actions: not capped")
    try:
        start = learner_before_episode(stored.session, stored.world_path, budget, trial,
                                       episode, [ep.actions for ep in episodes])
    except ValueError as err:
        raise StuckCaseError(str(err)) from None
    return StuckCase(stored.session, stored.world_path, budget, trial, start)


def oscillation(xy: np.ndarray, tail: int = 400) -> tuple[np.ndarray, np.ndarray]:
    """The distinct positions of the last ``tail`` steps of a trajectory (K, 2), rounded to
    1 mm, and how often each was visited: (M, 2) positions, (M,) counts, most first."""
    points, counts = np.unique(np.round(xy[-tail:], 3), axis=0, return_counts=True)
    order = np.argsort(-counts, kind="stable")
    return points[order], counts[order]


def stuck_figure(case: StuckCase, *, radius: float = 0.35, fig: Figure | None = None,
                 ax: Any = None) -> tuple[Figure, Any]:
    """A capped episode: trajectory, most-visited positions, the greedy actions of the
    cells within ``radius`` (m) of where it ended (arrows at the cell centres, coloured
    by max_j Q_ij), and at the two most-visited positions the action the robot prefers
    there (red: argmax_j of sum_i P_i Q_ij over the free actions)."""
    session, start = case.session, case.start
    world, cells = session.world(case.world_path), session.cells(case.world_path)
    fig, ax = new_axes(fig, ax, size=(7.0, 7.2))
    plot_world(world, fig=fig, ax=ax)
    xy = start.record["true_xy"]
    ax.plot(xy[:, 0], xy[:, 1], "-", color="tab:blue", linewidth=0.8, alpha=0.6,
            label=f"episode {start.episode}: {start.record['actions']} actions (capped)")
    points, counts = oscillation(xy)
    top = points[:3]
    ax.scatter(top[:, 0], top[:, 1], s=60, facecolor="none", edgecolor="red", zorder=7,
               label="most visited in the last 400 steps: " + ", ".join(map(str, counts[:3])))
    near = np.flatnonzero(np.linalg.norm(cells.centres - top[0], axis=1) < radius)
    greedy = start.learner.greedy_actions()[near]
    preferred = start.learner.Q[near].max(axis=1)
    u, v = np.cos(HEADINGS[greedy]), np.sin(HEADINGS[greedy])
    shown = preferred > 0
    arrows = ax.quiver(cells.centres[near[shown], 0], cells.centres[near[shown], 1], u[shown],
                       v[shown], preferred[shown], cmap="viridis", scale=25, width=0.006,
                       zorder=8)
    fig.colorbar(arrows, cax=ax.inset_axes([1.03, 0.0, 0.04, 1.0]),  # as tall as the axes
                 label="max_j Q_ij: the weight of the cell's greedy action")
    ax.plot(cells.centres[near, 0], cells.centres[near, 1], ".", color="tab:purple",
            markersize=3, zorder=8,
            label="cell centres (arrow: greedy action, coloured by its weight)")
    sim = session.simulator(case.world_path)
    for k, point in enumerate(top[:2]):
        sim.reset(point, heading=0.0)
        mask = sim.action_mask()
        idx, _, p = cells.activations(point)
        q = np.where(mask, start.learner.preferences(idx, p), -np.inf)
        theta = HEADINGS[int(np.argmax(q))]
        length = 0.4 * session.cfg.robot.step  # shorter than half the way between them
        ax.quiver(point[0], point[1], length * np.cos(theta), length * np.sin(theta),
                  angles="xy", scale_units="xy", scale=1.0, color="red", width=0.008, zorder=9,
                  label=None if k else "robot's greedy action at the circled positions")
    centre = top[0]
    ax.set_xlim(centre[0] - radius, centre[0] + radius)
    ax.set_ylim(centre[1] - radius, centre[1] + radius)
    ax.set_title(f"{world.name}, RB = {format_budget(case.budget)}, trial {case.trial}, "
                 f"episode {start.episode}: capped")
    ax.legend(loc="upper center", fontsize=7, bbox_to_anchor=(0.5, -0.08), frameon=False)
    return fig, ax
