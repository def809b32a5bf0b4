"""Top-view frames and GIF animations of a trial's episodes (``pcnav animate``).

:class:`TopView` draws a world once (:func:`pcnav.report.plots.plot_world`) and then moves a
few artists per frame: the robot (a disc with a heading tick), its trail, and a faint
greedy action field in the background (one arrow per place cell, along the heading of
its greedy action). The Gymnasium environment renders through it too.

:func:`animate_trial` turns a trial (:class:`TrialAnimation`, for instance of a stored
trial) into a GIF, one frame per action, long episodes subsampled to
``frames_per_episode`` frames.

Each episode shows the greedy field the learner had as the episode began (the
trial's ``greedy_per_episode`` snapshot): none in episode 1, whose weights start at
0, then the field left by the previous episode and its replay phase. Cells whose
value is still exactly 0 were never updated and have no preference: no arrow.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.animation import PillowWriter
from matplotlib.patches import Circle

from pcnav.config import RobotConfig
from pcnav.errors import PcnavError
from pcnav.files import atomic_path
from pcnav.geometry import HEADINGS
from pcnav.report.plots import PATH_COLORS, plot_world
from pcnav.report.progress import advance, progress_bar
from pcnav.report.tables import format_budget

POINT_ROBOT_DRAWN_RADIUS = 0.04
"""The point robot has no body; it is drawn as a disc of this radius (m)."""


def robot_drawn_radius(robot: RobotConfig) -> float:
    """Radius (m) of the disc that draws the robot: its body's, or the point robot's."""
    return robot.body_radius if robot.shape == "body" else POINT_ROBOT_DRAWN_RADIUS


class AnimationError(PcnavError):
    """A results folder, trial, world or budget that cannot be animated."""


class TopView:
    """A world seen from above, with a robot, its trail and an optional greedy field.

    world: a ``pcnav.sim.world.World``; robot_radius: radius of the robot's disc (m);
    cells: (N, 2) place-cell centres (m), needed for :meth:`show_field`; dpi: pixels per
    inch of :meth:`rgb` (the figure is 4.4 x 5.4 inches).
    """

    def __init__(self, world, robot_radius: float, cells: np.ndarray | None = None,
                 dpi: int = 80):
        self.fig, self.ax = plot_world(world)
        self.dpi = dpi
        self.fig.set_dpi(dpi)
        self.cells = None if cells is None else np.asarray(cells, dtype=float)
        self._field = None
        spacing = 0.1
        if self.cells is not None and len(self.cells) > 1:
            gaps = np.diff(np.unique(self.cells[:, 0]))
            spacing = float(gaps.min()) if len(gaps) else spacing
        self._arrow = 0.6 * spacing  # arrow length (m): shorter than the gap between cells
        (self._trail,) = self.ax.plot([], [], "-", color="tab:blue", linewidth=1.4, zorder=4)
        self._robot = Circle((0.0, 0.0), robot_radius, facecolor="magenta", edgecolor="black",
                             linewidth=0.8, zorder=7)
        self.ax.add_patch(self._robot)
        (self._heading,) = self.ax.plot([], [], "-", color="black", linewidth=1.5, zorder=8)
        self._radius = robot_radius

    def show_field(self, greedy: np.ndarray | None, learned: np.ndarray | None = None) -> None:
        """Draw the greedy action of every place cell as a faint arrow (None: no field).

        greedy: (N,) action index per cell; learned: (N,) bool, the cells whose weights
        were ever updated (the others have no preference and get no arrow).
        """
        if self._field is not None:
            self._field.remove()
            self._field = None
        if greedy is None:
            return
        if self.cells is None:
            raise ValueError("TopView: a greedy field needs the place-cell centres")
        keep = np.ones(len(self.cells), bool) if learned is None else np.asarray(learned, bool)
        theta = HEADINGS[np.asarray(greedy)[keep]]
        centres = self.cells[keep]
        self._field = self.ax.quiver(
            centres[:, 0], centres[:, 1], self._arrow * np.cos(theta), self._arrow * np.sin(theta),
            angles="xy", scale_units="xy", scale=1.0, pivot="middle", color="tab:gray",
            alpha=0.35, width=0.004, zorder=1)

    def show(self, trail: np.ndarray, heading: float, title: str,
             color: str = "tab:blue") -> None:
        """Put the robot at the end of ``trail`` ((K, 2) positions, m) facing ``heading``
        (rad), the trail drawn in ``color``, and set the title."""
        trail = np.asarray(trail, dtype=float).reshape(-1, 2)
        x, y = trail[-1]
        self._trail.set_data(trail[:, 0], trail[:, 1])
        self._trail.set_color(color)
        self._robot.center = (x, y)
        tip = 1.6 * self._radius
        self._heading.set_data([x, x + tip * np.cos(heading)], [y, y + tip * np.sin(heading)])
        self.ax.set_title(title, fontsize=8)

    def freeze_layout(self) -> None:
        """Lay the figure out once and keep it: the constrained layout otherwise runs
        again at every frame, and the frames would not line up anyway if it moved."""
        self.fig.canvas.draw()
        self.fig.set_layout_engine("none")

    def rgb(self) -> np.ndarray:
        """(H, W, 3) uint8: the current frame."""
        self.fig.canvas.draw()
        return np.asarray(self.fig.canvas.buffer_rgba())[:, :, :3].copy()


def frame_indices(actions: int, cap: int) -> np.ndarray:
    """Positions shown for an episode of ``actions`` actions: every one (actions + 1
    frames) or, above ``cap`` frames, ``cap`` evenly spaced ones, first and last included.

    Distinct and increasing, so no two frames of an episode are the same picture.
    """
    if cap < 2:
        raise AnimationError(f"--frames-per-episode {cap}: must be >= 2")
    n = min(actions + 1, cap)
    if n == 1:
        return np.zeros(1, dtype=np.int64)
    return (np.arange(n) * actions) // (n - 1)


def headings_along(xy: np.ndarray) -> np.ndarray:
    """(K,) heading at each position of a trajectory (K, 2): that of the move that led
    there (the robot turns to the action's heading, then drives); 0 at the start."""
    moves = np.diff(xy, axis=0)
    return np.concatenate([[0.0], np.arctan2(moves[:, 1], moves[:, 0])])


@dataclass
class TrialAnimation:
    """What :func:`animate_trial` draws: a world, its place-cell centres (N, 2), the
    robot's disc radius (m) and one ``TrialResult``."""

    world: object
    cells: np.ndarray
    robot_radius: float
    trial: object

    @classmethod
    def of(cls, stored) -> TrialAnimation:
        """The animation of a trial read back from a results folder
        (a ``pcnav.experiment.results.StoredTrial``)."""
        return cls(world=stored.world, cells=stored.cells.centres,
                   robot_radius=robot_drawn_radius(stored.config.robot), trial=stored.result)


def _field_for(episode: int, snapshot: dict) -> tuple[np.ndarray | None, np.ndarray, str]:
    """The greedy field the learner had as ``episode`` (1-4) began: (greedy (N,) or None,
    learned (N,) bool, the note for the frame's title)."""
    learned = snapshot["value_per_episode"][episode - 1] != 0
    if not learned.any():
        return None, learned, "no greedy field yet: nothing learned"
    return snapshot["greedy_per_episode"][episode - 1], learned, \
        "greedy field as the episode began"


MIN_FPS, MAX_FPS = 0.01, 100.0
"""The frame rates a GIF can hold: a frame lasts 1 to 65535 hundredths of a second."""


def animate_trial(data: TrialAnimation, out: str | Path, *, fps: float = 10.0,
                  frames_per_episode: int = 100, dpi: int = 80, progress: bool = False) -> int:
    """Write the GIF of a trial's episodes to ``out``; returns the number of frames.

    Frames: for each episode, :func:`frame_indices` of its true trajectory. The file
    appears whole or not at all (written beside ``out``, then renamed). ``progress``:
    a progress bar of the frames on stderr.
    """
    out = Path(out)
    if out.suffix.lower() != ".gif":
        raise AnimationError(f"--out {out}: must be a .gif file")
    if not out.resolve().parent.is_dir():
        raise AnimationError(f"--out {out}: no such folder {out.resolve().parent}")
    if not MIN_FPS <= fps <= MAX_FPS:
        raise AnimationError(f"--fps {fps:g}: must be in {MIN_FPS:g}..{MAX_FPS:g} (a GIF "
                             "frame lasts a whole number of 1/100 s, at most 655 s)")
    result = data.trial
    plan = [frame_indices(ep.actions, frames_per_episode) for ep in result.episodes]
    view = TopView(data.world, data.robot_radius, data.cells, dpi=dpi)
    snapshot = result.snapshot
    name = f"{result.world} RB={format_budget(result.budget)} trial {result.trial}"
    frames = 0
    bar = progress_bar(sum(len(shown) for shown in plan), "frame", enabled=progress)
    with bar, atomic_path(out) as tmp:
        writer = PillowWriter(fps=fps)
        with writer.saving(view.fig, tmp, dpi):
            for ep, shown in zip(result.episodes, plan, strict=True):
                greedy, learned, note = _field_for(ep.episode, snapshot)
                view.show_field(greedy, learned)
                xy = ep.true_xy
                headings = headings_along(xy)
                end = "goal" if ep.reached_goal else "capped"
                for i in shown:
                    # The action count in the title keeps every frame distinct: Pillow
                    # merges identical consecutive frames, which would change the count.
                    view.show(xy[:i + 1], headings[i], color=PATH_COLORS[(ep.start - 1) % 4],
                              title=f"{name}\nepisode {ep.episode}, start {ep.start}: "
                                    f"action {i}/{ep.actions} ({end})\n{note}")
                    if frames == 0:
                        view.freeze_layout()
                    writer.grab_frame()
                    frames += 1
                    advance(bar)
    return frames
