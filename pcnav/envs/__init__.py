"""Gymnasium environments: ``pcnav/MazeNav-v0``
(:class:`pcnav.envs.maze_nav.MazeNavEnv`; its docstring holds the contract)::

    import gymnasium as gym
    import pcnav

    env = gym.make("pcnav/MazeNav-v0", world="worlds/M104.toml", render_mode="rgb_array")

``import pcnav`` registers the environment (:func:`register`) when Gymnasium is
installed (the ``gym`` extra, ``pip install pcnav[gym]``), as Gymnasium documents:
``import pcnav`` (optionally ``gym.register_envs(pcnav)``) before ``gym.make``.
"""

from __future__ import annotations

from types import ModuleType

ENV_ID = "pcnav/MazeNav-v0"


def register(gymnasium: ModuleType) -> None:
    """Register ``pcnav/MazeNav-v0`` with ``gymnasium`` (once), with a TimeLimit of
    ``protocol.max_actions`` (4000) steps (``gym.make(..., max_episode_steps=N)``
    changes it) and, outermost, :class:`pcnav.envs.maze_nav.EpisodeGuard`."""
    from pcnav.config import ProtocolConfig

    if ENV_ID not in gymnasium.registry:
        guard = gymnasium.envs.registration.WrapperSpec(
            "EpisodeGuard", "pcnav.envs.maze_nav:EpisodeGuard", {})
        gymnasium.register(id=ENV_ID, entry_point="pcnav.envs.maze_nav:MazeNavEnv",
                           max_episode_steps=ProtocolConfig().max_actions,
                           additional_wrappers=(guard,))
