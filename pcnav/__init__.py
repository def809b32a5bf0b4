"""pcnav: place-cell actor-critic with path-matrix replay, on a PyBullet robot.

Layers (imports point one way, checked by tests/test_layers.py): the foundations
(``config``, ``errors``, ``geometry``, ``files``); ``pcnav.core`` (learning, no
PyBullet) and ``pcnav.sim`` (world, robot, sensing, planner; no learning) on them and
never on each other; ``pcnav.report`` (tables and figures); ``pcnav.experiment``
(trials, their records and store, sweeps) and ``pcnav.envs`` (Gymnasium); then
``pcnav.studies`` and, on top, the command line ``pcnav.cli``.
"""

__version__ = "0.1.0"
