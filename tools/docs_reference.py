"""The generated pages of the documentation site, from the code itself, so they cannot drift:

- ``reference/config.md``: every configuration key, its default, type, bounds and meaning,
  from the ``param`` metadata of pcnav.config.schema (and each study's own section);
- ``reference/cli.md``: every command's ``--help``, from its argparse parser;
- ``changelog.md``: the repository's CHANGELOG.md.

tools/mkdocs_hooks.py adds them to the site at build time (nothing is written into docs/);
tests/test_docs.py checks them. ``python tools/docs_reference.py config|cli`` prints one.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import typing
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def config_sections() -> dict[str, type]:
    """Every config section by name, ``[world]`` ... ``[detours]``, then the studies' own."""
    from pcnav.config import Config
    from pcnav.config.loading import STUDY_SECTIONS
    from pcnav.studies.change_config import ChangeConfig
    from pcnav.studies.compare_rl_units import RLConfig

    sections = {f.name: f.type if isinstance(f.type, type) else f.default_factory
                for f in dataclasses.fields(Config)}
    studies = {"rl": RLConfig, "change": ChangeConfig}
    missing = set(STUDY_SECTIONS) - set(studies)
    if missing:
        raise RuntimeError(f"study sections without documentation: {sorted(missing)}")
    return {**sections, **studies}


def type_name(hint) -> str:
    """A key's type as a reader writes it in TOML."""
    origin = typing.get_origin(hint)
    if origin is typing.Literal:
        return " | ".join(f'`"{a}"`' for a in typing.get_args(hint))
    if origin is list:
        return f"list of {type_name(typing.get_args(hint)[0])}"
    if origin is tuple:
        args = typing.get_args(hint)
        if len(args) == 2 and args[1] is Ellipsis:
            return f"list of {type_name(args[0])}"
        return f"list of {len(args)} {type_name(args[0])}"
    return {bool: "bool", int: "int", float: "float", str: "string"}.get(hint, str(hint))


def toml_value(value) -> str:
    """A default as it is written in a config file."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, tuple | list):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def section_keys(cls: type) -> list[dict]:
    """Each key of a section: name, default, type, bounds and doc (its ``param``)."""
    hints = typing.get_type_hints(cls)
    keys = []
    for f in dataclasses.fields(cls):
        default = f.default_factory() if f.default is dataclasses.MISSING else f.default
        meta = f.metadata
        bounds = [f"min {meta['min']:g}" if meta.get("min") is not None else "",
                  f"max {meta['max']:g}" if meta.get("max") is not None else ""]
        keys.append({"key": f.name, "default": default, "type": type_name(hints[f.name]),
                     "bounds": ", ".join(b for b in bounds if b),
                     "doc": str(meta.get("doc", "")).strip()})
    return keys


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def config_page() -> str:
    """reference/config.md."""
    from pcnav.config.loading import STUDY_SECTIONS

    out = ["# Configuration keys", "",
           "Generated from the `param` metadata of `pcnav/config/schema.py` (and of each "
           "study's own section) when the site is built: these defaults are the code's. "
           "Every key is optional; a config file sets any of them in its `[section]` "
           "table, and `--set section.key=value` sets one on the command line "
           "([how config files work](config-files.md)). `pcnav config` prints a resolved "
           "config with the same meanings:", "",
           "```sh", "pcnav config table1 --set robot.motion='\"dynamic\"' "
           "--set robot.shape='\"body\"'", "```", ""]
    for name, cls in config_sections().items():
        doc = (cls.__doc__ or "").strip()
        out += [f"## `[{name}]`", ""]
        if doc:
            out += [" ".join(doc.split()), ""]
        if name in STUDY_SECTIONS:
            out += [f"Read by `{STUDY_SECTIONS[name]}` only; every other command refuses a "
                    "config that has it.", ""]
        out += ["| key | default | type | bounds | meaning |", "|---|---|---|---|---|"]
        for k in section_keys(cls):
            out.append(f"| `{name}.{k['key']}` | `{_cell(toml_value(k['default']))}` | "
                       f"{_cell(k['type'])} | {k['bounds']} | {_cell(k['doc'])} |")
        out.append("")
    return "\n".join(out)


def _subcommands(parser: argparse.ArgumentParser) -> list[tuple[str, argparse.ArgumentParser]]:
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return list(action.choices.items())
    return []


def cli_page() -> str:
    """reference/cli.md: ``pcnav --help`` and every command's, in the parser's order."""
    from pcnav.cli.main import build_parser

    columns = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = "100"  # argparse wraps at $COLUMNS: the page is the same anywhere
    try:
        parser = build_parser()
        out = ["# Command line", "",
               "Generated from the argparse parsers of `pcnav/cli/` when the site is built: "
               "each section is the command's `--help`.", "",
               "```text", parser.format_help().rstrip(), "```", ""]

        def walk(prefix: str, p: argparse.ArgumentParser, level: int) -> None:
            for name, sub in _subcommands(p):
                out.extend([f"{'#' * level} `{prefix} {name}`", "", "```text",
                            sub.format_help().rstrip(), "```", ""])
                walk(f"{prefix} {name}", sub, min(level + 1, 4))

        walk("pcnav", parser, 2)
        return "\n".join(out)
    finally:
        if columns is None:
            os.environ.pop("COLUMNS", None)
        else:
            os.environ["COLUMNS"] = columns


def changelog_page() -> str:
    """changelog.md: CHANGELOG.md, whose links point into docs/, made relative to it."""
    return (ROOT / "CHANGELOG.md").read_text(encoding="utf-8").replace("](docs/", "](")


PAGES = {"reference/config.md": config_page, "reference/cli.md": cli_page,
         "changelog.md": changelog_page}
"""Generated page (path in the site) -> the function that writes it."""


if __name__ == "__main__":
    which = {"config": "reference/config.md", "cli": "reference/cli.md",
             "changelog": "changelog.md"}
    if len(sys.argv) != 2 or sys.argv[1] not in which:
        sys.exit(f"usage: {sys.argv[0]} {'|'.join(which)}")
    print(PAGES[which[sys.argv[1]]]())
