"""``pcnav world generate|check|plot`` through the real entry point."""

import json
import subprocess
import sys
from pathlib import Path

import pytest
from authors_format import REFERENCE, needs_reference, shipped_as_xml

from pcnav.cli.main import main


def test_generate_is_deterministic_and_check_reads_it(tmp_path, capsys):
    a, b = tmp_path / "a.toml", tmp_path / "b.toml"
    for out in (a, b):
        assert main(["world", "generate", "--walls", "5", "--seed", "3", "--out", str(out),
                     "--name", "W5"]) == 0
    assert a.read_bytes() == b.read_bytes()
    capsys.readouterr()
    assert main(["world", "check", str(a), "--json"]) == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert out["world"] == "W5" and len(out["starts"]) == 4
    for s in out["starts"]:
        assert isinstance(s["min_actions"], int) and 0 < s["euclidean_m"] <= s["min_actions"] * 0.08
    assert main(["world", "check", str(a), "--robot", "point"]) == 0
    assert "min_actions" in capsys.readouterr().out


def test_generate_says_what_it_is_doing_also_off_a_terminal(tmp_path, capsys):
    assert main(["world", "generate", "--walls", "2", "--seed", "1", "--out",
                 str(tmp_path / "w.toml")]) == 0
    err = capsys.readouterr().err  # (captured: not a terminal)
    assert err.startswith("pcnav: world generate: drawing up to 200 layouts of 2 walls")


def test_failures_exit_2_with_one_line_and_write_nothing(tmp_path, capsys):
    out = tmp_path / "big.toml"
    assert main(["world", "generate", "--walls", "500", "--seed", "1", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("pcnav: error: 500 walls") and err.count("\n") == 1
    assert not out.exists() and not list(tmp_path.iterdir())
    bad = tmp_path / "bad.toml"
    bad.write_text("arena = [")
    assert main(["world", "check", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"pcnav: error: {bad}: not valid TOML") and err.count("\n") == 1


def test_subprocess_error_has_no_traceback(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('arena = [-1.1, 1.1, -1.5, 1.5]\ngoal = [0.5, 1.0]\nstarts = []\nwalls = []\n')
    run = subprocess.run([sys.executable, "-m", "pcnav", "world", "check", str(bad)],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 2
    assert run.stderr == f"pcnav: error: {bad}: no start\n"


def test_plot_writes_a_png(tmp_path, capsys):
    world = Path(__file__).resolve().parents[1] / "worlds/M104.toml"
    png = tmp_path / "m104.png"
    assert main(["world", "plot", str(world), "--out", str(png), "--cells",
                 "--robot", "point"]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "minimum actions" in capsys.readouterr().out


def test_plot_world_composes_on_given_axes():
    from matplotlib.figure import Figure

    from pcnav.report.plots import plot_world
    from pcnav.sim.world import load_world

    w = load_world(Path(__file__).resolve().parents[1] / "worlds/M000.toml")
    fig = Figure()
    ax = fig.add_subplot()
    f2, a2 = plot_world(w, ax=ax, cells=[[0.0, 0.0, 0.16]])
    assert (f2, a2) == (fig, ax) and a2.get_xlim()[0] < -1.1


def test_plot_world_draws_the_gaps_too_narrow_for_the_body():
    from matplotlib.figure import Figure

    from pcnav.report.plots import plot_world
    from pcnav.sim.world import load_world

    w = load_world(Path(__file__).resolve().parents[1] / "worlds/M000.toml")
    gaps = [[0.9, 0.0, 1.1, 0.0], [-1.1, 0.5, -1.0, 0.5]]
    _, ax = plot_world(w, ax=Figure().add_subplot(), gaps=gaps)
    drawn = [line for line in ax.get_lines() if line.get_color() == "tab:gray"]
    assert [list(line.get_xdata()) for line in drawn] == [[0.9, 1.1], [-1.1, -1.0]]
    assert [line.get_label() for line in drawn][0] == "gap too narrow for the body"


@pytest.mark.parametrize("maze", ["M000", "M104", "M204"])
def test_check_reads_the_authors_xml_as_the_same_worlds_toml(tmp_path, maze, capsys):
    toml = Path(__file__).resolve().parents[1] / f"worlds/{maze}.toml"
    answers = []
    for world in (shipped_as_xml(tmp_path, maze), toml):
        assert main(["world", "check", str(world), "--robot", "point", "--json"]) == 0
        answers.append(json.loads(capsys.readouterr().out)["starts"])
    assert answers[0] == answers[1] and answers[0][0]["xy"] == [1.0, -1.4]


@needs_reference
@pytest.mark.parametrize("maze", ["open", "M104", "M204"])
def test_check_reproduces_the_authors_numbers(maze, capsys):
    assert main(["world", "check", str(REFERENCE / f"{maze}.xml"), "--robot", "point",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert [s["min_actions"] for s in out["starts"]] == [32, 37, 23, 13]
    assert out["starts"][0]["xy"] == [1.0, -1.4]


def test_check_and_plot_default_to_table_1s_robot_and_name_it(tmp_path, capsys):
    from pcnav.config import load_config
    from pcnav.experiment.trial import Session

    repo = Path(__file__).resolve().parents[1]
    world = str(repo / "worlds/M104.toml")
    table1 = Session(load_config(repo / "experiments/table1.toml")).optimal_actions(world)
    assert main(["world", "check", world, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["robot"] == "point"
    assert [s["min_actions"] for s in out["starts"]] == table1  # episodes.csv's optimal_actions
    assert main(["world", "check", world]) == 0
    assert "robot point" in capsys.readouterr().out
    assert main(["world", "plot", world, "--out", str(tmp_path / "w.png")]) == 0
    assert capsys.readouterr().out.strip() == \
        f"{tmp_path / 'w.png'}: M104, point robot, minimum actions " \
        + ", ".join(map(str, table1))
    assert main(["world", "check", world, "--robot", "body", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["robot"] == "body"


def test_generate_new_options_record_their_command(tmp_path, capsys):
    out = tmp_path / "r.toml"
    assert main(["world", "generate", "--walls", "6", "--wall-length", "0.3:0.6", "--seed", "9",
                 "--random-starts", "3", "--random-goal", "--out", str(out)]) == 0
    header = out.read_text().splitlines()[0]
    assert header.endswith("generate --walls 6 --wall-length 0.3:0.6 --random-starts 3 "
                           "--random-goal --seed 9")
    again = tmp_path / "again.toml"
    argv = header.split("made by: pcnav ", 1)[1].split() + ["--out", str(again)]
    assert main(argv) == 0  # the recorded command remakes the same file
    assert again.read_bytes() == out.read_bytes()
    capsys.readouterr()
    assert main(["world", "check", str(out), "--json"]) == 0
    assert len(json.loads(capsys.readouterr().out.strip().splitlines()[-1])["starts"]) == 3


@pytest.mark.parametrize("argv, message", [
    (["--wall-length", "abc"], "--wall-length 'abc': expected a length"),
    (["--wall-length", "0.5:0.2"], "low <= high"),
    (["--wall-length", "-1"], "expected a length"),
    (["--random-starts", "40"], "40 starts and goal cannot be 1 m apart"),
    (["--random-starts", "2", "--min-distance", "0.05"], "must exceed the goal radius"),
    (["--random-starts", "2", "--min-distance", "nan"], "--min-distance nan: must be a finite"),
    (["--random-goal", "--min-distance", "inf"], "--min-distance inf: must be a finite"),
    (["--min-distance", "-1"], "--min-distance -1: must be a finite"),
])
def test_impossible_generate_requests_exit_2(tmp_path, capsys, argv, message):
    out = tmp_path / "w.toml"
    assert main(["world", "generate", "--walls", "5", "--seed", "1", "--out", str(out)]
                + argv) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert not list(tmp_path.iterdir())


def test_suite_writes_every_world_and_its_commands(tmp_path, capsys, monkeypatch):
    import pcnav.sim.worldgen as worldgen

    monkeypatch.setattr(worldgen, "SUITE_CLASSES", ((0, 0.25), (3, 0.5)))
    monkeypatch.setattr(worldgen, "SUITE_WORLDS_PER_CLASS", 2)
    out = tmp_path / "suite"
    assert main(["world", "suite", "--seed", "5", "--out", str(out)]) == 0
    files = sorted(p.name for p in out.glob("*.toml"))
    assert files == ["00x0.25-1.toml", "00x0.25-2.toml", "03x0.50-1.toml", "03x0.50-2.toml"]
    readme = (out / "README.md").read_text()
    for line in readme.splitlines():
        if line.startswith("| 03x0.50-2 "):  # the README's command remakes that world alone
            command = line.split("`pcnav ")[1].rstrip("` |").split()
    single = tmp_path / "one.toml"
    assert main(command + ["--out", str(single)]) == 0
    assert single.read_bytes() == (out / "03x0.50-2.toml").read_bytes()
    assert main(["world", "suite", "--seed", "5", "--out", str(out)]) == 2
    assert "already exists" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["one.toml", "suite"]
