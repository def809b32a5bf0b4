"""Inputs that enter a sweep: bundled world names wherever a world is named, place-cell
files read only if they are regular files of bounded size, place cells that reach the
arena, a step cap no start's optimum exceeds. A refusal names the key and the file,
exits 2 and writes nothing."""

import os

import pytest
from sweep_helpers import refused, write_tiny_experiment

from pcnav.config import load_config
from pcnav.config.bundled import worlds
from pcnav.errors import ConfigError
from pcnav.experiment.sweep import MAX_CELL_PAIRS, validate
from pcnav.files import MAX_INPUT_BYTES


def files(folder):
    return sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*"))


@pytest.mark.parametrize("layout", ["/dev/zero", "fifo", "big.csv", "far.csv", "dense.csv"])
def test_a_place_cell_file_that_cannot_be_a_layout_is_refused_naming_key_and_file(
        tmp_path, capsys, layout):
    config = write_tiny_experiment(tmp_path)
    folder = tmp_path / "worlds"  # a config's layout is relative to the world's file
    os.mkfifo(folder / "fifo")
    with (folder / "big.csv").open("w") as big:
        big.write("x,y,r\n")
        big.write("0.1,0.1,0.1\n" * (MAX_INPUT_BYTES // 12 + 1))
    (folder / "far.csv").write_text("x,y,r\n10,10,0.2\n-10,3,0.5\n")
    (folder / "dense.csv").write_text("x,y,r\n" + "0.1,0.1,0.1\n" * 2100)  # 2.2e6 pairs
    before = files(tmp_path)
    expected = {"/dev/zero": "not a regular file", "fifo": "not a regular file",
                "big.csv": f"more than the {MAX_INPUT_BYTES:,}",
                "far.csv": "no place cell's field reaches into the arena",
                "dense.csv": f"2,100 place cells make 2,203,950 pairs of cells within reach "
                             f"of each other, more than a path matrix holds ({MAX_CELL_PAIRS:,})"
                }[layout]
    refused(capsys, ["run", str(config), "--out", str(tmp_path / "out"), "--workers", "1",
                     "--set", f'place_cells.layout="{layout}"'], "place_cells.layout",
            layout, expected)
    assert files(tmp_path) == before


def test_a_grid_too_sparse_to_cover_the_world_is_refused_naming_the_spot(tmp_path, capsys):
    config = write_tiny_experiment(tmp_path)  # 1 m x 1 m, fields of 0.16 m
    refused(capsys, ["run", str(config), "--out", str(tmp_path / "out"), "--workers", "1",
                     "--set", "place_cells.columns=4", "--set", "place_cells.rows=4"],
            "place_cells.columns x rows (4 x 4): the place cells leave free space of tiny "
            "that no field reaches above its border activation (place_cells.alpha): the "
            "largest spot is at (", "75.7 mm beyond every field, 0.333 m x 0.333 m apart")
    assert not (tmp_path / "out").exists()


def test_a_uniform_grid_too_dense_for_a_path_matrix_is_refused(tmp_path, capsys):
    config = write_tiny_experiment(tmp_path)
    refused(capsys, ["run", str(config), "--out", str(tmp_path / "out"), "--workers", "1",
                     "--set", "place_cells.columns=120", "--set", "place_cells.rows=120"],
            "place_cells.columns x rows (120 x 120): 14,400 place cells make")
    assert not (tmp_path / "out").exists()


def test_a_world_naming_a_fifo_as_its_cells_is_refused_naming_the_world(tmp_path, capsys):
    config = write_tiny_experiment(tmp_path)
    world = tmp_path / "worlds" / "tiny.toml"
    os.mkfifo(tmp_path / "worlds" / "cells.csv")
    world.write_text('place_cells = "cells.csv"\n' + world.read_text())
    refused(capsys, ["run", str(config), "--out", str(tmp_path / "out"), "--workers", "1"],
            f"{world}: place_cells", "cells.csv")  # refused by the world's loader, not read


def test_a_max_actions_below_a_starts_optimum_is_refused_up_front(tmp_path, capsys):
    config = write_tiny_experiment(tmp_path)
    refused(capsys, ["run", str(config), "--out", str(tmp_path / "out"), "--workers", "1",
                     "--set", "protocol.max_actions=3"], "protocol.max_actions: 3 is below")
    assert not (tmp_path / "out").exists()


def test_bundled_world_names_are_accepted_in_protocol_worlds(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # outside the repository
    session = validate(load_config(None, ['protocol.worlds=["M104"]']))
    try:
        assert session.cfg.protocol.worlds == [str(worlds()["M104"].resolve())]
    finally:
        session.close()
    session = validate(load_config(None))  # the default worlds/M000.toml ... M204
    try:
        assert [session.world(p).name for p in session.cfg.protocol.worlds] == \
            ["M000", "M104", "M204"]
    finally:
        session.close()
    with pytest.raises(ConfigError, match="protocol.worlds\\[0\\]: M999: no such file"):
        validate(load_config(None, ['protocol.worlds=["M999"]']))


XML = """<?xml version="1.0"?><world>
<wall x1="-1.1" y1="-1.5" x2="-1.1" y2="1.5" /><wall x1="-1.1" y1="1.5" x2="1.1" y2="1.5" />
<wall x1="1.1" y1="-1.5" x2="1.1" y2="1.5" /><wall x1="-1.1" y1="-1.5" x2="1.1" y2="-1.5" />
<wall x1="-0.5" y1="0.0" x2="-0.25" y2="0.0" />
<startPositions><pos x="1.0" y="-1.4" w="0.0" /></startPositions>
<feeder id="1" x="0.5" y="1.0" /></world>
"""


@pytest.mark.parametrize("number", ["1_0", "-0_5", "0.2_5"])
def test_an_xml_number_with_an_underscore_is_refused(tmp_path, capsys, number):
    world = tmp_path / "w.xml"
    world.write_text(XML.replace('x2="-0.25"', f'x2="{number}"'))
    refused(capsys, ["world", "check", str(world)], str(world),
            f"wall 5 attribute 'x2' must be a number of metres, not '{number}'")


@pytest.mark.parametrize(("key", "value", "field"), [
    ("goal_radius", "1e300", "goal_radius"),
    ("arena", "[-1e300, 1e300, -1e300, 1e300]", "arena[0]"),
    ("goal", "[0.2, 1e7]", "goal[1]"),
])
def test_a_world_number_no_maze_could_have_is_refused_naming_it(tmp_path, capsys, key, value,
                                                                 field):
    write_tiny_experiment(tmp_path)
    world = tmp_path / "worlds" / "tiny.toml"
    world.write_text("\n".join(f"{key} = {value}" if line.startswith(f"{key} =") else line
                               for line in world.read_text().splitlines()) + "\n")
    refused(capsys, ["world", "check", str(world)], str(world),
            f"{field} must be finite and within +-1e6 m")  # one line: no numpy warning


def test_a_repeated_noise_level_is_refused(tmp_path, capsys):
    config = write_tiny_experiment(tmp_path)
    refused(capsys, ["noise-sweep", str(config), "--level", "0.01", "--level", "0.01",
                     "--set", "robot.motion=dynamic", "--set", "robot.shape=body", "--out",
                     str(tmp_path / "out")],
            "robot.noise_levels: repeated level")
    assert not (tmp_path / "out").exists()


def test_a_pos_outside_start_positions_is_refused(tmp_path, capsys):
    """The authors' XML: only a <pos> inside <startPositions> is a start."""
    xml = tmp_path / "w.xml"
    walls = "".join(f'<wall x1="{a}" y1="{b}" x2="{c}" y2="{d}" />' for a, b, c, d in (
        (-1.1, -1.5, -1.1, 1.5), (-1.1, 1.5, 1.1, 1.5), (1.1, -1.5, 1.1, 1.5),
        (-1.1, -1.5, 1.1, -1.5)))
    xml.write_text(f'<world>{walls}<startPositions><pos x="1.0" y="-1.4" w="0" />'
                   '</startPositions><feeder id="1" x="0.5" y="1.0"><pos x="0.5" y="1.0" />'
                   "</feeder></world>")
    refused(capsys, ["world", "check", str(xml)], str(xml), "a <pos> outside <startPositions>")


def test_a_world_files_place_cells_must_be_a_regular_file(tmp_path, capsys):
    write_tiny_experiment(tmp_path)
    world = tmp_path / "worlds" / "tiny.toml"
    os.mkfifo(tmp_path / "worlds" / "cells.csv")
    world.write_text('place_cells = "cells.csv"\n' + world.read_text())
    refused(capsys, ["world", "check", str(world)], str(world), "place_cells",
            "not a regular file")


@pytest.mark.parametrize("override", ["world.goal_radius=1e300", "world.starts=[[0, 1e9]]",
                                      "world.arena=[-1e300, 1, -1, 1]"])
def test_world_config_numbers_are_bounded(override):
    with pytest.raises(ConfigError, match=override.partition("=")[0].replace(".", r"\.")):
        load_config(None, [override])
