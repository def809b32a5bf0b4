"""Sub-commands of ``pcnav``: each module defines ``register(subparsers)``."""
