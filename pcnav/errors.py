"""User-facing errors: one line naming the file (or field) and the reason.

The command line prints ``pcnav: error: <message>`` and exits with status 2 for any
``PcnavError``; everything else is a bug and keeps its traceback.
"""


class PcnavError(Exception):
    """Bad input from the user (a file, a field, a flag)."""


class ConfigError(PcnavError):
    """An experiment config that cannot be used."""


class WorldError(PcnavError):
    """A world file that cannot be loaded, or a world that is not valid."""
