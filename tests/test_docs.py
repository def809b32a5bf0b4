"""The documentation: every page of the site's navigation shows a command or code, every
config key has a description, the generated pages hold every key and command, the
README is short and its links hold, and the version is one. (``make docs`` builds the
site itself with ``mkdocs build --strict``; these tests need no mkdocs.)"""

import dataclasses
import importlib.util
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

import pcnav
from pcnav.cli.main import build_parser
from pcnav.experiment.records import EPISODE_COLUMNS

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"


def _tool(name):
    spec = importlib.util.spec_from_file_location(name, ROOT / "tools" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


reference = _tool("docs_reference")
doc_commands = _tool("run_doc_commands")
def nav_pages() -> list[str]:
    """Every page mkdocs.yml's nav names (read without a YAML parser)."""
    text = (ROOT / "mkdocs.yml").read_text()
    nav = text[text.index("\nnav:"):]
    return re.findall(r"^\s+- (?:[^:\n]+: )?([\w/.-]+\.md)\s*$", nav, flags=re.M)


def page_text(page: str) -> str:
    if page in reference.PAGES:
        return reference.PAGES[page]()
    return (DOCS / page).read_text(encoding="utf-8")


def code_blocks(text: str) -> list[str]:
    return re.findall(r"^```[\w-]*\n(.*?)^```", text, flags=re.M | re.S)


def test_the_nav_names_the_sites_pages():
    pages = nav_pages()
    assert len(pages) >= 25 and len(set(pages)) == len(pages)
    for page in pages:
        assert page in reference.PAGES or (DOCS / page).is_file(), page
    for section in ("tutorial.md", "howto/worlds.md", "howto/sweeps.md", "howto/export.md",
                    "howto/gym.md", "howto/noise-sweep.md", "howto/animations.md",
                    "howto/extend.md", "reference/config.md", "reference/cli.md",
                    "reference/api.md", "reference/formats.md", "reference/guarantees.md",
                    "model.md", "choices.md", "benchmarks.md", "localization.md"):
        assert section in pages


@pytest.mark.parametrize("page", nav_pages())
def test_every_page_in_the_nav_has_a_command_or_code_block(page):
    blocks = [b for b in code_blocks(page_text(page)) if b.strip()]
    assert blocks, f"docs/{page}: no code block (a command to run, or code)"


def test_every_config_key_has_a_description():
    for name, cls in reference.config_sections().items():
        for f in dataclasses.fields(cls):
            doc = str(f.metadata.get("doc", "")).strip()
            assert len(doc.split()) >= 2, f"{name}.{f.name}: no description (param's doc)"


def test_the_config_page_has_every_key_with_its_default_and_type():
    page = reference.config_page()
    for name, cls in reference.config_sections().items():
        assert f"## `[{name}]`" in page
        for key in reference.section_keys(cls):
            row = next(line for line in page.splitlines()
                       if line.startswith(f"| `{name}.{key['key']}` |"))
            assert f"`{reference.toml_value(key['default'])}`".replace("|", "\\|") in row
            assert key["type"].replace("|", "\\|") in row
    assert "| `robot.time_step` | `0.016666666666666666` | float |" in page
    assert "| `robot.solver_iterations` | `80` | int |" in page


def test_the_model_copies_no_default_table():
    model = (DOCS / "model.md").read_text(encoding="utf-8")
    assert "| `robot.time_step` |" not in model and "1/240 s" not in model
    assert "`robot.time_step` = 1/60 s" in model


def test_the_cli_page_has_every_command():
    page = reference.cli_page()
    parser = build_parser()
    commands = next(a for a in parser._actions if hasattr(a, "choices") and a.choices)
    for name in commands.choices:
        assert f"## `pcnav {name}`" in page
    for sub in ("world generate", "world check", "world plot", "world suite",
                "plot trajectory"):
        assert f"`pcnav {sub}`" in page


def test_the_formats_page_lists_the_episodes_columns_in_order():
    text = (DOCS / "reference/formats.md").read_text(encoding="utf-8")
    table = text[text.index("## episodes.csv"):]
    columns = re.findall(r"^\| `(\w+)` \|", table, flags=re.M)
    assert tuple(columns[:len(EPISODE_COLUMNS)]) == EPISODE_COLUMNS
    assert "unmapped" in text


def _commands(text: str):
    for block in code_blocks(text):
        for line in block.replace("\\\n", " ").splitlines():
            line = line.split("  #")[0].strip()
            if line.startswith("pcnav ") and not re.search(r"[\[\]<>]|\.\.\.|CONFIG|DIR", line):
                yield line


def readme_and_guides():
    pages = [ROOT / "README.md", DOCS / "index.md", DOCS / "tutorial.md",
             *sorted((DOCS / "howto").glob("*.md"))]
    return [(p.relative_to(ROOT).as_posix(), c) for p in pages
            for c in _commands(p.read_text(encoding="utf-8"))]


@pytest.mark.parametrize("where, command", readme_and_guides())
def test_every_pcnav_command_of_the_readme_and_the_guides_parses(where, command):
    argv = shlex.split(command)[1:]
    try:
        build_parser().parse_args(argv)
    except SystemExit as stop:  # --help and --version exit 0; bad flags exit 2
        assert stop.code == 0, f"{where}: {command}"


def test_the_readme_is_short_and_its_links_hold():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert len(readme.splitlines()) <= 200
    assert "make run" in readme and "make test" in readme
    links = re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", readme)
    assert any(link.startswith("docs/") for link in links)
    for link in links:
        if not link.startswith("http") and link != "docs/localization.md":
            assert (ROOT / link).exists(), link


def test_the_repository_names_no_folder_outside_itself():
    outside = ["/".join(("..", "shared")), "/".join(("shared", "reference"))]  # not spelt out
    files = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True,
                           check=True).stdout.split()
    for name in files:
        path = ROOT / name
        if path.suffix in {".py", ".md", ".toml", ".yml", ".cff", ""} and path.is_file():
            text = path.read_text(encoding="utf-8", errors="replace")
            assert not any(needle in text for needle in outside), name


def test_one_version_for_the_package_the_cli_the_citation_and_the_site():
    out = subprocess.run([sys.executable, "-m", "pcnav", "--version"], capture_output=True,
                         text=True, check=True).stdout.strip()
    assert out == f"pcnav {pcnav.__version__}"
    cff = (ROOT / "CITATION.cff").read_text(encoding="utf-8")
    assert re.search(rf"^version: {re.escape(pcnav.__version__)}$", cff, flags=re.M)
    assert "Reinforcement Learning and Place Cell Replay in Spatial Navigation" in cff
    pyproject = (ROOT / "pyproject.toml").read_text(encoding="utf-8")
    assert 'dynamic = ["version"]' in pyproject and 'attr = "pcnav.__version__"' in pyproject
    assert "version" in (ROOT / "tools/mkdocs_hooks.py").read_text(encoding="utf-8")
    for name in ("LICENSE", "CHANGELOG.md"):
        assert (ROOT / name).is_file()


def test_ci_runs_the_tutorial_and_every_how_to_as_the_pages_say():
    todo = {page.relative_to(ROOT).as_posix(): list(doc_commands.blocks(page))
            for page in doc_commands.pages([])}
    assert "docs/tutorial.md" in todo and "docs/howto/gym.md" in todo
    for page, blocks in todo.items():
        assert blocks, f"{page}: nothing for CI to run"
    tutorial = "\n".join(doc_commands.shell_script(code)
                         for _, lang, code in todo["docs/tutorial.md"] if lang == "sh")
    assert "pcnav run experiments/table1.toml --workers 2 --trials 1" in tutorial
    assert "pcnav run navigate --world myworld.toml --trials 2 --out results/myworld" in tutorial
    assert "make " not in tutorial and "git clone" not in tutorial
    heredoc = doc_commands.shell_script("cat > w.toml <<'TOML'\nname = \"w\"\nTOML\npcnav list")
    assert heredoc.splitlines()[1:] == ["cat > w.toml <<'TOML'", 'name = "w"', "TOML",
                                        "pcnav list"]
