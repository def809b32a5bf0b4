"""pcnav installed from a wheel, far from its source tree: the bundled configs, worlds and
robot come with it, and a short dynamic trial runs from an unrelated folder.

The wheel is built from a copy of the sources (nothing is written into the checkout)
and installed without its dependencies into a fresh venv that borrows them from the
venv running the tests, so the test needs no network and takes seconds, not minutes.
"""

import os
import shutil
import subprocess
import sys
import sysconfig
import venv
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SOURCES = ("pyproject.toml", "README.md", "pcnav", "robots", "worlds", "experiments")


def run(command: list, cwd: Path, **kwargs) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    done = subprocess.run([str(c) for c in command], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=300, **kwargs)
    assert done.returncode == 0, f"{command}: exit {done.returncode}\n{done.stdout}{done.stderr}"
    return done


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> dict:
    """A venv outside the checkout with pcnav installed from a freshly built wheel."""
    root = tmp_path_factory.mktemp("install")
    source = root / "source"
    source.mkdir()
    for name in SOURCES:
        copy = shutil.copytree if (REPO / name).is_dir() else shutil.copy2
        copy(REPO / name, source / name, **(
            {"ignore": shutil.ignore_patterns("__pycache__")} if (REPO / name).is_dir() else {}))
    pip = [sys.executable, "-m", "pip", "--disable-pip-version-check", "--no-input"]
    run([*pip, "wheel", "--no-deps", "--no-build-isolation", "-w", root / "dist", source], root)
    (wheel,) = (root / "dist").glob("pcnav-*.whl")
    env = root / "venv"
    venv.create(env, with_pip=False)
    python = env / "bin" / "python"
    run([*pip, "--python", python, "install", "--no-deps", "--no-compile", wheel], root)
    purelib = Path(run([python, "-c", "import sysconfig; print(sysconfig.get_paths()"
                                      "['purelib'])"], root).stdout.strip())
    # The dependencies, borrowed after pcnav is installed (pip would take the editable
    # pcnav they sit beside for this one); a plain path entry runs none of their .pth files.
    (purelib / "borrowed_dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    elsewhere = root / "elsewhere"
    elsewhere.mkdir()
    return {"wheel": wheel, "python": python, "pcnav": env / "bin" / "pcnav",
            "purelib": purelib, "cwd": elsewhere}


def test_the_wheel_holds_every_module_and_every_bundled_file(installed):
    names = set(zipfile.ZipFile(installed["wheel"]).namelist())
    for folder, package in (("pcnav", "pcnav"), ("robots", "pcnav/robots"),
                            ("worlds", "pcnav/worlds"), ("experiments", "pcnav/experiments")):
        for path in (REPO / folder).rglob("*"):
            if path.is_file() and "__pycache__" not in path.parts:
                assert f"{package}/{path.relative_to(REPO / folder).as_posix()}" in names, path


def test_the_installed_pcnav_is_the_wheel_and_finds_its_bundled_files(installed):
    done = run([installed["python"], "-c", "import pcnav, pcnav.config.bundled as b; "
                "print(pcnav.__file__); print(b.urdf_path()); print(b.config_file('table1'))"],
               installed["cwd"])
    lines = done.stdout.split()
    assert all(Path(line).is_relative_to(installed["purelib"] / "pcnav") for line in lines)
    listing = run([installed["pcnav"], "list"], installed["cwd"]).stdout
    for name in ("table1", "table1_dynamic", "odometry_noise", "M000", "M104", "M204"):
        assert f"  {name} " in listing
    # The README's commands, written at the repository's root, run here too.
    check = run([installed["pcnav"], "world", "check", "worlds/M104.toml"], installed["cwd"])
    assert check.stdout.startswith("M104: 10 walls")
    config = run([installed["pcnav"], "config", "experiments/table1.toml"], installed["cwd"])
    assert 'trials = 50' in config.stdout


def test_a_short_dynamic_trial_runs_from_another_folder(installed):
    done = run([installed["pcnav"], "run", "table1_dynamic", "--trials", "1", "--budget", "0",
                "--world", "M000", "--workers", "1", "--no-progress", "--no-figures",
                "--set", "protocol.max_actions=40"], installed["cwd"])  # M000: 37 at least
    assert "1 of 1 trials to run" in done.stdout
    out = installed["cwd"] / "results" / "table1_dynamic"
    assert (out / "results.sqlite").is_file() and (out / "table1.md").is_file()
    config = run([installed["pcnav"], "config", "table1_dynamic"], installed["cwd"]).stdout
    assert 'motion = "dynamic"' in config


def test_the_examples_run_from_another_folder(installed):
    done = run([installed["python"], REPO / "examples" / "random_policy.py"], installed["cwd"])
    assert "actions" in done.stdout
