"""The simulator layer: worlds, the PyBullet scene and robot, sensing, the planner.

Knows nothing of learning: it moves a robot and tells what it senses.
"""
