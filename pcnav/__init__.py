"""pcnav: place-cell actor-critic with path-matrix replay, on a PyBullet robot.

From Python: ``pcnav.open_results(folder)`` reads a results folder of ``pcnav run``
(:mod:`pcnav.experiment.results`; imported on first use); ``import pcnav`` registers the
Gymnasium environment ``pcnav/MazeNav-v0`` (:mod:`pcnav.envs`) when Gymnasium is
installed, as Gymnasium documents: ``import pcnav`` (optionally ``gym.register_envs(pcnav)``)
before ``gym.make``.

Layers (imports point one way, checked by tests/test_layers.py): the foundations
(``config``, ``errors``, ``geometry``, ``files``); ``pcnav.core`` (learning, no
PyBullet) and ``pcnav.sim`` (world, robot, sensing, planner; no learning) on them and
never on each other; ``pcnav.report`` (tables and figures); ``pcnav.experiment``
(trials, their records and store, sweeps) and ``pcnav.envs`` (Gymnasium); then
``pcnav.studies`` and, on top, the command line ``pcnav.cli``.
"""

__version__ = "0.1.0"

try:
    import gymnasium
except ImportError:  # no gym extra: nothing to register with
    pass
else:
    from pcnav.envs import register

    register(gymnasium)


def __getattr__(name: str):
    if name == "open_results":  # imported on first use: it pulls in numpy and sqlite
        from pcnav.experiment.results import open_results

        return open_results
    raise AttributeError(f"module 'pcnav' has no attribute {name!r}")
