"""MaskablePPO (sb3-contrib) on ``pcnav/MazeNav-v0``, trained under a schedule of starts
and scored like pcnav's learner: the extra step ratio A / M - 1 of episodes from a start
(M: the planner's optimal actions, A capped at ``protocol.max_actions``).

Needs the ``rl`` extra (torch, stable-baselines3, sb3-contrib). The observation is the
place-cell activations and the pose, flattened into one (N + 3,) vector (the state pcnav's
learner sees, plus the pose) for SB3's ``MlpPolicy``; every PPO hyperparameter is SB3's
default but the rollout length (``rl.n_steps``, and shorter when a budget is smaller).
Torch runs on one thread, seeded by ``torch.manual_seed``; the environments are seeded
from the unit's ``np.random.SeedSequence``.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable, Sequence

import gymnasium as gym
import numpy as np
import torch
from gymnasium.wrappers import FlattenObservation
from sb3_contrib import MaskablePPO
from stable_baselines3.common.logger import Logger
from stable_baselines3.common.vec_env import DummyVecEnv

from pcnav.config import Config

ENV_ID = "pcnav/MazeNav-v0"
"""The Gymnasium id ``import pcnav`` registers (pcnav.envs)."""

Probabilities = Callable[[np.ndarray, np.ndarray], np.ndarray]
"""A policy for scoring: (n, N + 3) observations and (n, 8) masks -> (n, 8) probabilities."""


class StartSchedule(gym.Wrapper):
    """Chooses each episode's start by the env steps taken so far.

    segments: ``[(start, steps), ...]`` run in order: an episode that ends inside a
    segment starts again from its start, the end of a segment truncates the episode,
    and the last start goes on after the last segment. None: the environment's own
    random start. Also keeps the process time spent in ``step`` (``env_cpu``, s).
    """

    def __init__(self, env: gym.Env, segments: Sequence[tuple[int, int]] | None = None):
        super().__init__(env)
        self.segments = list(segments or [])
        self.steps = 0
        self.env_cpu = 0.0

    def _segment(self) -> tuple[int, float]:
        """(start, the step count at which its segment ends; inf for the last)."""
        end = 0
        for start, steps in self.segments[:-1]:
            end += steps
            if self.steps < end:
                return start, end
        return self.segments[-1][0], math.inf

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        if self.segments:
            options = {**(options or {}), "start": self._segment()[0]}
        return self.env.reset(seed=seed, options=options)

    def step(self, action):
        t0 = time.process_time()
        end = self._segment()[1] if self.segments else math.inf
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.steps += 1
        truncated = truncated or (self.steps == end and not terminated)
        self.env_cpu += time.process_time() - t0
        return obs, reward, terminated, truncated, info


class TimedPPO(MaskablePPO):
    """MaskablePPO that counts its gradient steps and the process time of its training:
    all of it (``learn_cpu``: rollouts and updates) and its updates (``train_cpu``)."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.gradient_steps = 0
        self.train_cpu = self.learn_cpu = 0.0

    def learn_more(self, steps: int) -> None:
        """``steps`` more env steps of training (rounded up to whole rollouts)."""
        t0 = time.process_time()
        with warnings.catch_warnings():  # a rollout smaller than a minibatch is meant
            warnings.simplefilter("ignore", UserWarning)
            self.learn(steps, reset_num_timesteps=False)
        self.learn_cpu += time.process_time() - t0

    def train(self) -> None:
        t0 = time.process_time()
        super().train()
        self.train_cpu += time.process_time() - t0
        samples = self.n_steps * self.n_envs
        self.gradient_steps += self.n_epochs * math.ceil(samples / self.batch_size)

    @property
    def env_cpu(self) -> float:
        """Process time inside the training environments' ``step`` (s)."""
        return sum(env.env_cpu for env in self.env.envs)


def make_env(world_path: str, cfg: Config, segments=None) -> gym.Env:
    """One training or scoring environment: the place-cell observation flattened."""
    env = gym.make(ENV_ID, world=world_path, config=cfg, place_cells=True,
                   max_episode_steps=cfg.protocol.max_actions)
    return StartSchedule(FlattenObservation(env), segments)


def split_segments(segments: Sequence[tuple[int, int]], n_envs: int) -> list[list]:
    """Each segment's steps shared out between ``n_envs`` environments, in order."""
    return [[(start, steps // n_envs + (i < steps % n_envs)) for start, steps in segments]
            for i in range(n_envs)]


def rollout_length(budget: int, n_envs: int, n_steps: int) -> int:
    """Steps per environment per rollout that spend ``budget`` in equal rollouts of at most
    ``n_steps`` (the last rollout over by fewer than ``n_envs`` x rollouts steps)."""
    rollouts = math.ceil(budget / (n_envs * n_steps))
    return max(2, math.ceil(budget / (n_envs * rollouts)))


def new_ppo(world_path: str, cfg: Config, n_envs: int, n_steps: int, seeds: np.random.SeedSequence,
            segments: Sequence[tuple[int, int]] | None = None) -> TimedPPO:
    """A fresh MaskablePPO on ``n_envs`` environments, seeded from ``seeds``; segments as
    :class:`StartSchedule`'s (shared out between the environments), None: random starts."""
    ppo_seed, env_seed = (int(s.generate_state(1)[0]) for s in seeds.spawn(2))
    shares = split_segments(segments, n_envs) if segments else [None] * n_envs
    venv = DummyVecEnv([lambda share=share: make_env(world_path, cfg, share) for share in shares])
    torch.set_num_threads(1)
    torch.manual_seed(ppo_seed)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        model = TimedPPO("MlpPolicy", venv, n_steps=n_steps, seed=ppo_seed, device="cpu",
                         verbose=0)
    # A logger with no output: SB3's default makes an empty $TMPDIR/SB3-<time> folder
    # at every learn().
    model.set_logger(Logger(folder=None, output_formats=[]))
    venv.seed(env_seed)
    return model


def ppo_probabilities(model: MaskablePPO) -> Probabilities:
    """The trained policy's action probabilities, masked as in training."""
    def probabilities(obs: np.ndarray, masks: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            dist = model.policy.get_distribution(torch.as_tensor(obs, dtype=torch.float32),
                                                 action_masks=masks)
            return dist.distribution.probs.numpy().astype(float)
    return probabilities


def sample_actions(probabilities: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """One action per row of (n, 8) probabilities; an action of probability 0 never."""
    cumulative = np.cumsum(probabilities, axis=1)
    cumulative /= cumulative[:, -1:]
    return np.argmax(rng.random((len(cumulative), 1)) < cumulative, axis=1)


def score(policy: Probabilities, envs: Sequence[gym.Env], start: int,
          rng: np.random.Generator) -> list[int]:
    """Actions of one episode per environment from ``start`` (1-based), run side by side
    under ``policy`` (actions drawn from ``rng``), each ended at the goal or the cap."""
    obs = [env.reset(options={"start": start})[0] for env in envs]
    actions = [0] * len(envs)
    running = list(range(len(envs)))
    while running:
        masks = np.array([envs[i].unwrapped.action_masks() for i in running], dtype=bool)
        chosen = sample_actions(policy(np.array([obs[i] for i in running]), masks), rng)
        still = []
        for i, action in zip(running, chosen, strict=True):
            obs[i], _, terminated, truncated, _ = envs[i].step(int(action))
            actions[i] += 1
            if not (terminated or truncated):
                still.append(i)
        running = still
    return actions


def extra_step_ratios(actions: Sequence[int], optimal: int) -> list[float]:
    """A / M - 1 of each episode (0: optimal)."""
    return [a / optimal - 1.0 for a in actions]


def learning_cost(model: TimedPPO) -> dict:
    """What a model's training has cost so far."""
    return {"env_steps": int(model.num_timesteps), "gradient_steps": model.gradient_steps,
            "learn_cpu": model.learn_cpu, "train_cpu": model.train_cpu, "env_cpu": model.env_cpu}
