"""The package's layers, read from its import graph (every import, at module level or
inside a function): the graph has no cycle, not even inside a layer; each layer imports
only the layers below it; nothing imports the command line; the report takes no
experiment object untyped; the simulator reaches the package's resources (the URDF, the
bundled worlds) only through the configuration package; and no module grows past ~400
lines."""

import ast
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import pcnav

PACKAGE = Path(pcnav.__file__).parent

FOUNDATIONS = ("pcnav.config", "pcnav.errors", "pcnav.geometry", "pcnav.files")

ALLOWED = {
    "foundations": {"foundations"},
    "core": {"foundations", "core"},
    "sim": {"foundations", "sim"},
    "report": {"foundations", "report"},
    "experiment": {"foundations", "core", "sim", "report", "experiment"},
    "envs": {"foundations", "core", "sim", "report", "envs"},
    "studies": {"foundations", "core", "sim", "report", "experiment", "studies"},
    "cli": {"foundations", "core", "sim", "report", "experiment", "studies", "cli"},
    "entry": {"envs", "experiment", "cli"},
}
"""The layers each layer may import. ``entry``: ``pcnav/__init__`` (the Gymnasium
registration, ``open_results``) and ``__main__``."""

FORBIDDEN_EXTERNAL = {"core": {"pybullet", "pybullet_utils", "matplotlib", "gymnasium"},
                      "sim": {"matplotlib", "gymnasium"}}
"""Third-party packages a layer must not import: the learning core runs without PyBullet."""

RESOURCE_MODULES = ("importlib.resources", "importlib_resources", "pkg_resources",
                    "pcnav.robots", "pcnav.worlds", "pcnav.experiments")
"""What reads the package's resources; pcnav.config.bundled is the one module that may."""

LINE_LIMIT = Path(__file__).resolve().parent.parent / "tools" / "line_limit.py"


def modules(root: Path) -> dict[str, Path]:
    """Module name -> file of every module of the package at ``root``."""
    names = {}
    for path in sorted(root.rglob("*.py")):
        parts = (root.name, *path.relative_to(root).with_suffix("").parts)
        names[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return names


def _imported(node: ast.AST, module: str, is_package: bool, names: dict) -> list[str]:
    """The modules an import statement imports: ``from a import b`` imports the module
    ``a.b`` if there is one, else ``a`` (b is a name in it)."""
    if isinstance(node, ast.Import):
        return [alias.name for alias in node.names]
    if isinstance(node, ast.ImportFrom):
        base = node.module or ""
        if node.level:
            package = module.split(".") if is_package else module.split(".")[:-1]
            base = ".".join(package[:len(package) - node.level + 1] + ([base] if base else []))
        return [f"{base}.{a.name}" if f"{base}.{a.name}" in names else base for a in node.names]
    return []


def import_graph(root: Path) -> tuple[dict[str, set[str]], dict[str, set[str]]]:
    """(internal, external): for each module, the package's modules it imports and the
    top-level third-party packages it imports."""
    names = modules(root)
    internal, external = {}, {}
    for name, path in names.items():
        internal[name], external[name] = set(), set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            for target in _imported(node, name, path.name == "__init__.py", names):
                if target.split(".")[0] != root.name:
                    if target:
                        external[name].add(target.split(".")[0])
                    continue
                while target not in names:  # import pcnav.x.y where y is no module
                    target = target.rpartition(".")[0]
                if target != name:
                    internal[name].add(target)
    return internal, external


def cycles(internal: dict[str, set[str]]) -> list[list[str]]:
    """Every import cycle: the strongly connected components of more than one module
    (Tarjan's algorithm), each sorted, in name order."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found = []

    def visit(module: str) -> None:
        index[module] = low[module] = len(index)
        stack.append(module)
        for target in sorted(internal.get(module, ())):
            if target not in index:
                visit(target)
                low[module] = min(low[module], low[target])
            elif target in stack:
                low[module] = min(low[module], index[target])
        if low[module] == index[module]:
            component = []
            while not component or component[-1] != module:
                component.append(stack.pop())
            if len(component) > 1:
                found.append(sorted(component))

    for module in sorted(internal):
        if module not in index:
            visit(module)
    return sorted(found)


def untyped_experiment_objects(root: Path) -> list[str]:
    """Parameters of report/ annotated ``Any`` other than matplotlib axes (``ax``): the
    report names what it reads of an experiment (pcnav.report.sources)."""
    found = []
    for path in sorted((root / "report").glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                arguments = node.args.posonlyargs + node.args.args + node.args.kwonlyargs
                found += [f"{path.stem}.{node.name}({a.arg})" for a in arguments
                          if "Any" in ast.unparse(a.annotation or ast.Constant(None))
                          and a.arg != "ax"]
    return found


def resource_reaches(root: Path, package: str = "sim") -> list[str]:
    """Imports of ``package`` that reach the package's resources other than through the
    configuration package (pcnav.config: ``urdf_path``, ``world_file``), as
    'module -> imported'."""
    found = []
    for path in sorted((root / package).rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and not node.level:
                targets = [node.module or ""] + [f"{node.module}.{a.name}" for a in node.names]
            else:
                continue
            found += [f"{package}.{path.stem} -> {target}" for target in targets
                      if target in RESOURCE_MODULES]
    return sorted(set(found))


def layer(module: str) -> str:
    if module in FOUNDATIONS or module.rpartition(".")[0] in FOUNDATIONS:
        return "foundations"
    parts = module.split(".")
    if len(parts) == 1 or parts[1] == "__main__":
        return "entry"
    return parts[1]


def violations(internal: dict[str, set[str]], external: dict[str, set[str]]) -> list[str]:
    """Every import that breaks the layering, as 'importer -> imported (why)'."""
    found = []
    for module, targets in sorted(internal.items()):
        if layer(module) not in ALLOWED:
            found.append(f"{module}: in no layer")
            continue
        for target in sorted(targets - {"pcnav"}):  # the root's own imports are checked
            if layer(target) not in ALLOWED[layer(module)]:
                found.append(f"{module} -> {target} ({layer(module)} may not import "
                             f"{layer(target)})")
        for package in sorted(external[module] & FORBIDDEN_EXTERNAL.get(layer(module), set())):
            found.append(f"{module} -> {package} ({layer(module)} may not import {package})")
    return found


def test_the_import_graph_has_no_cycle():
    assert cycles(import_graph(PACKAGE)[0]) == []


def test_every_import_points_down_the_layers():
    assert violations(*import_graph(PACKAGE)) == []


def test_the_report_takes_no_untyped_experiment_object():
    assert untyped_experiment_objects(PACKAGE) == []


def test_the_simulator_reaches_resources_only_through_the_config_package(tmp_path):
    """pcnav.sim reads the URDF (and any other bundled file) through pcnav.config; a
    module of it that opens the package's resources itself is named."""
    assert resource_reaches(PACKAGE) == []
    root = tmp_path / "pcnav"
    shutil.copytree(PACKAGE, root, ignore=shutil.ignore_patterns("__pycache__"))
    (root / "sim" / "robot.py").write_text((root / "sim" / "robot.py").read_text()
                                           + "\n\ndef _urdf():\n    from importlib import "
                                           "resources\n    return resources\n")
    (root / "sim" / "world.py").write_text((root / "sim" / "world.py").read_text()
                                           + "\nimport pcnav.worlds\n")
    assert resource_reaches(root) == ["sim.robot -> importlib.resources",
                                      "sim.world -> pcnav.worlds"]


def test_import_linter_finds_no_cycle():
    """The same graph, as import-linter reads it (.importlinter: acyclic_siblings)."""
    pytest.importorskip("importlinter")
    done = subprocess.run([sys.executable, "-c", "import sys; from importlinter.cli import "
                           "lint_imports_command as c; sys.argv = ['lint-imports', "
                           "'--no-cache']; c()"], cwd=PACKAGE.parent, capture_output=True,
                          text=True)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "Contracts: 1 kept, 0 broken." in done.stdout


def test_the_checker_catches_a_forbidden_import(tmp_path):
    """The real package with one forbidden import added (inside a function, where it is
    easy to miss) and a module outside every layer: exactly those are reported."""
    root = tmp_path / "pcnav"
    shutil.copytree(PACKAGE, root, ignore=shutil.ignore_patterns("__pycache__"))
    assert violations(*import_graph(root)) == []
    with (root / "core" / "replay.py").open("a") as handle:
        handle.write("\n\ndef _draw():\n    from ..report.plots import new_axes\n"
                     "    return new_axes\n")
    (root / "sim" / "world.py").write_text((root / "sim" / "world.py").read_text()
                                           + "\nimport pybullet  # fine in sim\n")
    (root / "report" / "tables.py").write_text((root / "report" / "tables.py").read_text()
                                               + "\nfrom pcnav.experiment.trial import Session\n")
    (root / "misc.py").write_text("from pcnav.cli.main import main\n")
    assert violations(*import_graph(root)) == [
        "pcnav.core.replay -> pcnav.report.plots (core may not import report)",
        "pcnav.misc: in no layer",
        "pcnav.report.tables -> pcnav.experiment.trial (report may not import experiment)"]


def test_the_checker_catches_a_cycle_inside_a_layer(tmp_path):
    """A cycle inside one layer, closed by an import in a function (as both of the
    package's cycles once were), is found; so is one through a package's re-exports."""
    root = tmp_path / "pcnav"
    shutil.copytree(PACKAGE, root, ignore=shutil.ignore_patterns("__pycache__"))
    assert cycles(import_graph(root)[0]) == []
    with (root / "core" / "alias.py").open("a") as handle:
        handle.write("\n\ndef _tables():\n    from pcnav.core import replay\n"
                     "    return replay\n")
    (root / "geometry.py").write_text((root / "geometry.py").read_text()
                                      + "\nfrom pcnav.config import RobotConfig\n")
    found = cycles(import_graph(root)[0])
    assert ["pcnav.core.alias", "pcnav.core.replay"] in found
    assert any({"pcnav.config", "pcnav.config.rules", "pcnav.geometry"} <= set(c) for c in found)
    assert untyped_experiment_objects(root) == []
    (root / "report" / "tables.py").write_text((root / "report" / "tables.py").read_text()
                                               + "\n\ndef f(store: Any, ax: Any):\n    pass\n")
    assert untyped_experiment_objects(root) == ["tables.f(store)"]


def test_no_module_is_over_400_lines(tmp_path):
    """The lint (tools/line_limit.py) passes on the package, and names a long module."""
    lint = [sys.executable, str(LINE_LIMIT)]
    done = subprocess.run(lint, capture_output=True, text=True)
    assert done.returncode == 0, done.stdout
    (tmp_path / "long.py").write_text("x = 1\n" * 401)
    (tmp_path / "short.py").write_text("x = 1\n" * 400)
    done = subprocess.run([*lint, str(tmp_path)], capture_output=True, text=True)
    assert (done.returncode, done.stdout) == (1, f"{tmp_path / 'long.py'}: 401 lines (at most "
                                                 "400)\n")
