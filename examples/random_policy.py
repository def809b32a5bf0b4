"""A random policy that respects the action mask in pcnav/MazeNav-v0 (trains nothing).

Runs from any folder: the world is the bundled M104."""
import gymnasium as gym

import pcnav
from pcnav.config import world_file

gym.register_envs(pcnav)  # import pcnav registers pcnav/MazeNav-v0; this says so
env = gym.make("pcnav/MazeNav-v0", world=world_file("M104"))  # the bundled worlds/M104.toml
env.action_space.seed(0)
obs, info = env.reset(seed=0, options={"start": 1})
terminated = truncated = False
while not (terminated or truncated):
    action = env.action_space.sample(mask=info["action_mask"])
    obs, reward, terminated, truncated, info = env.step(action)
print(f"{info['actions']} actions, {'goal reached' if terminated else 'capped'}, reward {reward}")
env.close()
