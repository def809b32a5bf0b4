"""Gymnasium environments: ``pcnav/MazeNav-v0``
(:class:`pcnav.envs.maze_nav.MazeNavEnv`; its docstring holds the contract)::

    import gymnasium as gym
    import pcnav

    env = gym.make("pcnav/MazeNav-v0", world="worlds/M104.toml", render_mode="rgb_array")

``import pcnav`` registers the environment: at once when Gymnasium is already imported,
else the moment it is (:func:`register_on_import`). Gymnasium itself is never imported
here, so ``import pcnav`` stays fast and works without it (the ``gym`` extra,
``pip install pcnav[gym]``, installs it).
"""

from __future__ import annotations

import importlib.util
import sys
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


class _RegisterAfterLoading:
    """Loader of the gymnasium module that registers the environment once it has run."""

    def __init__(self, loader):
        self._loader = loader

    def create_module(self, spec):
        return self._loader.create_module(spec)

    def exec_module(self, module: ModuleType) -> None:
        self._loader.exec_module(module)
        register(module)


class _GymnasiumImportHook:
    """A ``sys.meta_path`` finder that only notices ``import gymnasium``, then leaves."""

    def find_spec(self, name, path=None, target=None):
        if name != "gymnasium":
            return None
        sys.meta_path.remove(self)
        spec = importlib.util.find_spec(name)
        if spec is not None and spec.loader is not None:
            spec.loader = _RegisterAfterLoading(spec.loader)
        return spec


def register_on_import() -> None:
    """Register with Gymnasium now if it is imported, else as soon as it is."""
    if "gymnasium" in sys.modules:
        register(sys.modules["gymnasium"])
    elif not any(isinstance(f, _GymnasiumImportHook) for f in sys.meta_path):
        sys.meta_path.insert(0, _GymnasiumImportHook())
