"""Gymnasium environments. Importing this package registers ``pcnav/MazeNav-v0``
(:class:`pcnav.envs.maze_nav.MazeNavEnv`; its docstring holds the contract)::

    import gymnasium as gym
    import pcnav.envs  # noqa: F401  (registers the environment)

    env = gym.make("pcnav/MazeNav-v0", world="worlds/M104.toml", render_mode="rgb_array")

Needs the ``gym`` extra (``pip install pcnav[gym]``).
"""

import gymnasium as gym

gym.register(id="pcnav/MazeNav-v0", entry_point="pcnav.envs.maze_nav:MazeNavEnv")
