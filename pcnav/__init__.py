"""pcnav: place-cell actor-critic with path-matrix replay, on a PyBullet robot.

Layers (imports point one way): ``pcnav.core`` (learning, no PyBullet) and
``pcnav.sim`` (world, robot, sensing, planner; no learning) both rest on
``pcnav.geometry`` and ``pcnav.config``; ``pcnav.runner`` joins them into episodes
and trials; ``pcnav.experiment`` runs sweeps; ``pcnav.cli`` is the command line.
"""

__version__ = "0.1.0"
