"""The command line: ``main`` builds the parser, ``options`` parses the flags several
commands share, and each other module adds one sub-command through
``register(subparsers)``."""
