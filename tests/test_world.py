"""World files: the pcnav TOML format, the authors' XML, validation on load."""

from pathlib import Path

import numpy as np
import pytest
from authors_format import REFERENCE, needs_reference, shipped_as_xml

from pcnav.config import RobotConfig, WorldConfig, footprint_of
from pcnav.errors import WorldError
from pcnav.geometry import wall_distances
from pcnav.sim.world import World, load_world, save_world, to_toml

POINT = footprint_of(RobotConfig(shape="point"))

TOML = """name = "tiny"
arena = [-1.1, 1.1, -1.5, 1.5]
goal = [0.5, 1.0]
starts = [[1.0, -1.4], [-1.0, 0.1]]
walls = [[-0.5, 0.0, -0.25, 0.0]]
"""


def write(tmp_path, text, name="w.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_toml_defaults_and_round_trip(tmp_path):
    w = load_world(write(tmp_path, TOML))
    assert w.name == "tiny" and w.walls.shape == (1, 4) and w.starts.shape == (2, 2)
    cfg = WorldConfig()
    assert w.goal_radius == cfg.goal_radius and w.wall_thickness == cfg.wall_thickness
    out = tmp_path / "copy.toml"
    save_world(w, out)
    again = load_world(out)
    for field in ("walls", "starts", "goal"):
        np.testing.assert_array_equal(getattr(again, field), getattr(w, field))
    assert again.arena == w.arena and again.name == w.name
    assert not list(tmp_path.glob(".*tmp"))  # the atomic write left nothing behind


def test_place_cells_path_is_relative_to_the_file(tmp_path):
    (tmp_path / "cells").mkdir()
    (tmp_path / "cells/c.csv").write_text("x,y,r\n0,0,0.16\n")
    w = load_world(write(tmp_path, TOML + 'place_cells = "cells/c.csv"\n'))
    assert Path(w.place_cells) == (tmp_path / "cells/c.csv").resolve()
    sub = tmp_path / "sub"
    sub.mkdir()
    save_world(w, sub / "w.toml")
    assert 'place_cells = "../cells/c.csv"' in (sub / "w.toml").read_text()
    assert Path(load_world(sub / "w.toml").place_cells) == Path(w.place_cells)


@pytest.mark.parametrize("edit, problem", [
    (lambda t: t + "walls = [", "not valid TOML"),
    (lambda t: t.replace('goal = [0.5, 1.0]\n', ""), "missing 'goal'"),
    (lambda t: t.replace("starts = [[1.0, -1.4], [-1.0, 0.1]]", "starts = []"), "no start"),
    (lambda t: t.replace("[0.5, 1.0]", '[0.5, "a"]'), "goal[1] must be a number"),
    (lambda t: t.replace("[0.5, 1.0]", "[0.5, nan]"), "must be finite"),
    (lambda t: t.replace("[0.5, 1.0]", "[0.5, inf]"), "must be finite"),
    (lambda t: t.replace("-0.25, 0.0]]", "-0.5, 0.0]]"), "wall 1 [-0.5, 0.0, -0.5, 0.0] has zero"),
    (lambda t: t.replace("[1.0, -1.4]", "[1.3, -1.4]"), "start 1 (1.3, -1.4) lies outside"),
    (lambda t: t.replace("[0.5, 1.0]", "[-0.4, 0.02]"), "goal (-0.4, 0.02) lies 0.015 m from"),
    (lambda t: t.replace("-0.25, 0.0]]", "-0.25, 0.0], [-1.1, 0.2, -0.9, 0.2],"
                         " [-0.9, 0.2, -0.9, 0.0], [-0.9, 0.0, -1.1, 0.0]]"
                         ).replace("[-1.0, 0.1]", "[-1.0, 0.1]"),
     "start 2 (-1, 0.1) cannot reach the goal"),
    (lambda t: t + "colour = 3\n", "unknown key 'colour'"),
])
def test_every_invalid_file_is_one_line_naming_file_and_problem(tmp_path, edit, problem):
    p = write(tmp_path, edit(TOML))
    with pytest.raises(WorldError) as err:
        load_world(p, footprint=POINT)
    msg = str(err.value)
    assert msg.startswith(f"{p}: ") and problem in msg and "\n" not in msg


def test_missing_file_and_unknown_format(tmp_path):
    with pytest.raises(WorldError, match="no such file"):
        load_world(tmp_path / "nope.toml")
    with pytest.raises(WorldError, match="unknown world format"):
        load_world(write(tmp_path, TOML, "w.json"))


XML = """<?xml version="1.0"?><world>
<wall x1="-1.1" y1="-1.5" x2="-1.1" y2="1.5" /><wall x1="-1.1" y1="1.5" x2="1.1" y2="1.5" />
<wall x1="1.1" y1="-1.5" x2="1.1" y2="1.5" /><wall x1="-1.1" y1="-1.5" x2="1.1" y2="-1.5" />
<wall x1="-0.5" y1="0.0" x2="-0.25" y2="0.0" />
<startPositions><pos x="1.0" y="-1.4" w="0.0" /><pos x="-1.0" y="0.1" w="0.0" /></startPositions>
<feeder id="1" x="0.5" y="1.0" /></world>
"""


def test_xml_gives_the_same_world_as_toml(tmp_path):
    a = load_world(write(tmp_path, XML, "w.xml"))
    b = load_world(write(tmp_path, TOML))
    assert a.arena == b.arena
    for field in ("walls", "starts", "goal"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field))
    assert (a.goal_radius, a.wall_thickness) == (b.goal_radius, b.wall_thickness)


@pytest.mark.parametrize("edit, problem", [
    (lambda t: t.replace("</world>", ""), "not valid XML"),
    (lambda t: t.replace('<feeder id="1" x="0.5" y="1.0" />', ""), "no goal"),
    (lambda t: t.replace('x2="-0.25"', 'x2="abc"'), "wall 5 attribute 'x2' must be a number"),
    (lambda t: t.replace('x2="-0.25"', 'x2="nan"'), "must be finite"),
    (lambda t: t.replace(' y="0.1" w', ' w'), "start 2: missing attribute 'y'"),
    (lambda t: t.replace('x1="1.1" y1="-1.5" x2="1.1"', 'x1="1.0" y1="-1.5" x2="1.0"'),
     "do not close a rectangular arena"),
])
def test_invalid_xml(tmp_path, edit, problem):
    p = write(tmp_path, edit(XML), "w.xml")
    with pytest.raises(WorldError) as err:
        load_world(p)
    assert str(err.value).startswith(f"{p}: ") and problem in str(err.value)


def test_wall_distances_against_hand_values():
    walls = np.array([[0.0, 0.0, 1.0, 0.0]])
    pts = np.array([[0.5, 0.3], [0.5, 0.004], [1.3, 0.0], [1.3, 0.4], [-0.3, -0.4]])
    np.testing.assert_allclose(wall_distances(pts, walls, 0.01),
                               [0.295, 0.0, 0.3, np.hypot(0.3, 0.395), np.hypot(0.3, 0.395)],
                               atol=1e-12)


def test_body_clearance_is_stricter_than_the_point_robot(tmp_path):
    text = TOML.replace("[0.5, 1.0]", "[-0.4, 0.05]")  # 0.045 m from the wall's box
    load_world(write(tmp_path, text), footprint=POINT)
    body = footprint_of(RobotConfig(shape="body"))
    assert body.clearance > 0.045
    with pytest.raises(WorldError, match=f"inside the robot's clearance of {body.clearance:g} m"):
        load_world(write(tmp_path, text))


@pytest.mark.parametrize("maze", ["M000", "M104", "M204"])
@pytest.mark.parametrize("shape", ["point", "body"])
def test_mazes_in_the_authors_xml_load_for_both_robots_as_their_toml(tmp_path, maze, shape):
    footprint = footprint_of(RobotConfig(shape=shape))
    w = load_world(shipped_as_xml(tmp_path, maze), footprint=footprint)
    toml = load_world(Path(__file__).resolve().parents[1] / f"worlds/{maze}.toml",
                      footprint=footprint)
    assert w.name == maze and w.arena == toml.arena
    for field in ("walls", "starts", "goal"):
        np.testing.assert_array_equal(getattr(w, field), getattr(toml, field))
    assert len(w.walls) == {"M000": 0, "M104": 10}.get(maze, 20)


@needs_reference
@pytest.mark.parametrize("maze", ["open", "M104", "M204", "M100", "M200"])
@pytest.mark.parametrize("shape", ["point", "body"])
def test_the_authors_mazes_load_for_both_robots(maze, shape):
    w = load_world(REFERENCE / f"{maze}.xml", footprint=footprint_of(RobotConfig(shape=shape)))
    assert w.arena == (-1.1, 1.1, -1.5, 1.5) and len(w.starts) == 4
    assert len(w.walls) == {"open": 0, "M104": 10, "M100": 10}.get(maze, 20)


def test_committed_worlds_are_valid_for_both_robots():
    root = Path(__file__).resolve().parents[1] / "worlds"
    for name, n in (("M000", 0), ("M104", 10), ("M204", 20)):
        for shape in ("point", "body"):
            w = load_world(root / f"{name}.toml", footprint=footprint_of(RobotConfig(shape=shape)))
            assert w.name == name and len(w.walls) == n


def test_to_toml_writes_floats_exactly():
    w = World("x", (-1.1, 1.1, -1.5, 1.5), np.array([[0.1 + 0.2, 0.0, 0.3, 0.25]]),
              np.array([[1.0, -1.4]]), np.array([0.5, 1.0]), 0.1, 0.01)
    assert "0.30000000000000004" in to_toml(w)
