"""Every bad input is a clean refusal: exit status 2, one short message on stderr (no
traceback), no results folder created, nothing written anywhere (a matrix of cases)."""

import os
import sqlite3

import pytest
from sweep_helpers import TINY_WORLD, stored_tiny_run, write_tiny_experiment

from pcnav.cli.main import main
from pcnav.sim.world import MAX_WALLS


def tree(folder):
    """Every path under ``folder`` (to see that nothing was written)."""
    return sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*"))


def refused(capsys, argv, *expected):
    """Run ``pcnav argv``: exit 2, at most 3 lines on stderr, no traceback, every
    ``expected`` text in the message; returns the message."""
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) <= 3 and "Traceback" not in err, err
    assert err.startswith("pcnav: error: ")
    for text in expected:
        assert text in err, err
    return err


def world_with(**changes):
    """The tiny world's TOML with some top-level keys' values replaced (TOML text)."""
    lines = []
    for line in TINY_WORLD.splitlines():
        key = line.split(" = ")[0]
        lines.append(f"{key} = {changes.pop(key)}" if key in changes else line)
    return "\n".join(lines + [f"{k} = {v}" for k, v in changes.items()]) + "\n"


DEEP = "[" * 5000 + "]" * 5000

BAD_WORLDS = {
    "a 400-digit integer coordinate": (world_with(goal="[0.2, " + "9" * 400 + "]"),
                                       "goal[1] must be a number of metres"),
    "a deeply nested array": (world_with(walls=DEEP), "nested too deeply"),
    "a coordinate as a string": (world_with(goal='["0.5", 0.3]'), "goal[0] must be a number"),
    "an arena of size 0": (world_with(arena="[0.5, 0.5, -0.5, 0.5]"),
                           "arena [0.5, 0.5, -0.5, 0.5] is empty"),
    "a start inside the goal radius": (
        world_with(starts="[[0.25, 0.3], [-0.38, -0.38]]"), "start 1 (0.25, 0.3) lies within"),
    "a name that leaves the folder": (world_with(name='"../../escaped"'), "name '../../escaped'"),
    "a name with a newline": (world_with(name='"a\\nb"'), "a world name is"),
    "a name with a bar": (world_with(name='"a|b"'), "name 'a|b'"),
    "too many walls": (world_with(walls="[" + ", ".join(["[0, 0, 0.1, 0]"] * (MAX_WALLS + 1))
                                  + "]"), f"more than the {MAX_WALLS}"),
}


@pytest.mark.parametrize("case", BAD_WORLDS)
def test_a_bad_world_is_refused_by_run_and_world_check(tmp_path, capsys, case):
    text, expected = BAD_WORLDS[case]
    config = write_tiny_experiment(tmp_path)
    (tmp_path / "worlds" / "tiny.toml").write_text(text)
    before = tree(tmp_path)
    world = str(tmp_path / "worlds" / "tiny.toml")
    refused(capsys, ["run", str(config), "--out", str(tmp_path / "out"), "--workers", "1"],
            world, expected)
    refused(capsys, ["world", "check", world], world, expected)
    assert tree(tmp_path) == before


BAD_CONFIGS = {
    "a deeply nested array": ("learning", f"gamma = {DEEP}", "maximum recursion depth"),
    "a 400-digit integer for a number": ("learning", "gamma = " + "9" * 400,
                                         "learning.gamma: must be finite"),
    "a place-cell radius of 0": ("place_cells", "radius = 0", "place_cells.radius: must be > 0"),
    "a robot step of 0": ("robot", "step = 0", "robot.step: must be > 0"),
    "more trials than a sweep plans": ("protocol", "trials = 1e12", "protocol.trials: 1e+12"),
    "more trials than 64 bits hold": ("protocol", "trials = 1e20", "protocol.trials"),
}


@pytest.mark.parametrize("case", BAD_CONFIGS)
def test_a_bad_config_is_refused_naming_file_and_key(tmp_path, capsys, case):
    section, line, expected = BAD_CONFIGS[case]
    sections = {"protocol": 'worlds = ["worlds/tiny.toml"]\nbudgets = [0]\nmax_actions = 60',
                section: line}
    config = write_tiny_experiment(tmp_path, "\n".join(
        f"[{name}]\n{body}\n" for name, body in sections.items()))
    if section == "protocol":
        config.write_text(f'[protocol]\nworlds = ["worlds/tiny.toml"]\n{line}\n')
    before = tree(tmp_path)
    refused(capsys, ["run", str(config), "--out", str(tmp_path / "out"), "--workers", "1"],
            str(config), expected)
    assert tree(tmp_path) == before


def test_a_step_too_short_for_the_planner_says_so(tmp_path, capsys):
    config = write_tiny_experiment(tmp_path)
    before = tree(tmp_path)
    refused(capsys, ["run", str(config), "--set", "robot.step=0.001", "--set",
                     "world.planner_nodes=200", "--out", str(tmp_path / "out")],
            "start 1 (0.38, -0.38): no path to the goal found within 200 lattice nodes of "
            "0.001 m moves (world.planner_nodes)", "robot.step too short")
    assert tree(tmp_path) == before


def test_out_below_a_file_or_not_writable(tmp_path, capsys, monkeypatch):
    config = write_tiny_experiment(tmp_path)
    (tmp_path / "file").write_text("x")
    before = tree(tmp_path)
    refused(capsys, ["run", str(config), "--out", str(tmp_path / "file" / "out")],
            "file is a file, not a folder")
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o555)
    if os.geteuid() == 0:  # root writes anywhere: let os.access answer by the mode bits
        monkeypatch.setattr("pcnav.experiment.folder.os.access",
                            lambda path, mode: os.stat(path).st_mode & 0o200 != 0)
    refused(capsys, ["run", str(config), "--out", str(locked / "out")],
            f"{locked} is not writable")
    locked.chmod(0o755)
    assert tree(tmp_path) == sorted(before + ["locked"])


def test_world_generate_refuses_bad_flags(tmp_path, capsys):
    (tmp_path / "folder.toml").mkdir()
    refused(capsys, ["world", "generate", "--walls", "2", "--seed", "-5", "--out",
                     str(tmp_path / "w.toml")], "--seed -5: must be >= 0")
    refused(capsys, ["world", "generate", "--walls", "2", "--seed", "1", "--out",
                     str(tmp_path / "folder.toml")], "is a folder")
    refused(capsys, ["world", "generate", "--walls", "2", "--seed", "1", "--name", "../x",
                     "--out", str(tmp_path / "w.toml")], "--name '../x'")
    assert tree(tmp_path) == ["folder.toml"]


def test_a_damaged_results_database_is_refused(tmp_path, capsys):
    out = stored_tiny_run(tmp_path, "--trials", "2", "--budget", "0")
    database = out / "results.sqlite"
    with sqlite3.connect(database) as db:
        page = db.execute("PRAGMA page_size").fetchone()[0]
    data = bytearray(database.read_bytes())
    assert len(data) > 24 * page
    data[2 * page:22 * page] = os.urandom(20 * page)  # 20 garbage pages in the middle
    database.write_bytes(bytes(data))
    config = tmp_path / "tiny.toml"
    refused(capsys, ["run", str(config), "--out", str(out), "--trials", "2", "--budget", "0",
                     "--workers", "1"], str(database), "damaged")
    refused(capsys, ["animate", str(out), "--trial", "0", "--out", str(tmp_path / "a.gif")],
            str(database), "damaged")


def test_ten_thousand_valid_walls_are_refused_at_once_with_the_limit(tmp_path, capsys):
    walls = [f"[{-49 + c:.1f}, {-49 + r:.1f}, {-48.75 + c:.2f}, {-49 + r:.1f}]"
             for r in range(100) for c in range(100)]  # 0.25 m walls 1 m apart
    world = tmp_path / "big.toml"
    world.write_text('arena = [-50.0, 50.0, -50.0, 50.0]\ngoal = [49.5, 49.5]\n'
                     'starts = [[-49.5, -49.5]]\nwalls = [' + ", ".join(walls) + "]\n")
    refused(capsys, ["world", "check", str(world)], f"10000 interior walls, more than the "
            f"{MAX_WALLS} pcnav plans over")


def test_a_bug_is_one_line_too_and_its_traceback_is_behind_debug(tmp_path, capsys,
                                                                 monkeypatch):
    def bug(cfg, out, **kwargs):
        return 1 / 0

    monkeypatch.setattr("pcnav.experiment.sweep.run_sweep", bug)
    config = write_tiny_experiment(tmp_path)
    refused(capsys, ["run", str(config), "--out", str(tmp_path / "out")],
            "internal error: ZeroDivisionError: division by zero (pcnav --debug shows where)")
    with pytest.raises(ZeroDivisionError):
        main(["--debug", "run", str(config), "--out", str(tmp_path / "out")])
