"""The experiment's objects as the report reads them: structural types, so that report/
names what it reads without importing the experiment layer above it. Any object with
these attributes will do; pcnav.experiment's are the ones a sweep passes."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Protocol

import numpy as np

from pcnav.config import Config


class Episode(Protocol):
    """One online episode (pcnav.experiment.records.EpisodeRecord)."""

    episode: int
    start: int
    actions: int
    optimal_actions: int
    capped: bool
    true_xy: np.ndarray
    """(actions + 1, 2) where the robot was (m)."""
    odometry_xy: np.ndarray
    """(actions + 1, 2) where it believed it was (m)."""


class Trial(Protocol):
    """A stored trial (pcnav.experiment.records.TrialResult)."""

    budget: int
    trial: int
    episodes: Sequence[Episode]
    snapshot: dict
    """The learner after episode 1: ``value``, ``strongest``, ``strength`` per cell."""


class TrialKey(Protocol):
    """One trial of a sweep (pcnav.experiment.backend.TrialSpec)."""

    world_path: str
    budget: int
    trial: int

    @property
    def key(self) -> tuple[str, int, int]:
        """(world name, budget, trial), the store's key."""


class TrialStore(Protocol):
    """A sweep's results (pcnav.experiment.store.ResultStore)."""

    def episode_rows(self, keys: Iterable[tuple[str, int, int]] | None = None) -> list[dict]:
        """The episodes' table rows, of the trials ``keys`` (None: all)."""

    def load_trial(self, world: str, budget: int, trial: int) -> Trial:
        """One stored trial, whole."""


class Worlds(Protocol):
    """A sweep's worlds and what they give the figures (pcnav.experiment.trial.Session)."""

    cfg: Config

    def world(self, path: str):
        """The world of ``path`` (pcnav.sim.world.World)."""

    def cells(self, path: str):
        """Its place cells (pcnav.core.place_cells.PlaceCells: ``centres``)."""

    def optimal_paths(self, path: str) -> list[np.ndarray]:
        """The optimal path from each of its starts, (M + 1, 2) m each."""
