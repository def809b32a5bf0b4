"""A random policy that respects the action mask in pcnav/MazeNav-v0 (trains nothing).

Runs from any folder: the world file is found beside this example."""
from pathlib import Path

import gymnasium as gym

import pcnav  # noqa: F401  (registers pcnav/MazeNav-v0)

world = Path(__file__).resolve().parents[1] / "worlds" / "M104.toml"
env = gym.make("pcnav/MazeNav-v0", world=world)
env.action_space.seed(0)
obs, info = env.reset(seed=0, options={"start": 1})
terminated = truncated = False
while not (terminated or truncated):
    action = env.action_space.sample(mask=info["action_mask"])
    obs, reward, terminated, truncated, info = env.step(action)
print(f"{info['actions']} actions, {'goal reached' if terminated else 'capped'}, reward {reward}")
env.close()
