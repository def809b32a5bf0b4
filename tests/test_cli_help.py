"""The command line's conventions: --version, complete help, choices shown."""

import importlib
import importlib.metadata

import pytest

import pcnav
from pcnav.cli.main import COMMANDS, build_parser, main


def _subparsers(parser):
    """{name: parser} of every sub-command, nested ones (``world check``) included."""
    found = {}
    for action in parser._actions:
        for name, sub in getattr(action, "choices", None).items() \
                if isinstance(getattr(action, "choices", None), dict) else ():
            found[name] = sub
            found.update({f"{name} {k}": v for k, v in _subparsers(sub).items()})
    return found


def test_version_is_the_installed_one(capsys):
    with pytest.raises(SystemExit) as done:
        main(["--version"])
    assert done.value.code == 0
    assert capsys.readouterr().out == f"pcnav {pcnav.__version__}\n"
    assert pcnav.__version__ == importlib.metadata.version("pcnav")


@pytest.mark.parametrize("module", COMMANDS)
def test_each_command_shows_its_whole_description_without_markup(module):
    parsers = _subparsers(build_parser())
    doc = importlib.import_module(module).__doc__
    name = doc.split("``pcnav ")[1].split()[0].removesuffix("``:")
    text = parsers[name].format_help()
    last = doc.strip().replace("``", "").splitlines()[-1].strip()
    assert last in text  # the description is not cut after its first line
    assert "``" not in text and ":mod:" not in text


def test_no_help_has_raw_markup_and_choices_are_shown():
    parsers = _subparsers(build_parser())
    assert "``" not in build_parser().format_help()
    for name, parser in parsers.items():
        assert "``" not in parser.format_help(), name
    assert "--motion {kinematic,dynamic}" in parsers["run"].format_help()
    assert "{path-matrix,none,max-connection" in parsers["budget-curve"].format_help()
    assert "--robot {point,body}" in parsers["world check"].format_help()
