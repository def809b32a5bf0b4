"""Change pairs (issue 28): a wall across the learnt route with a detour that exists, a wall
removed to open a shortcut, walls added and removed as a config lists them, and the
``pcnav world change`` command that writes a pair."""

import numpy as np
import pytest
from sweep_helpers import refused

from pcnav.cli.main import main
from pcnav.errors import WorldError
from pcnav.geometry import crosses_any_wall
from pcnav.sim.change_pairs import (
    ROBOTS,
    blocked_route,
    changed_world,
    check_pair,
    new_walls,
    opened_shortcut,
)
from pcnav.sim.planner import min_actions, optimal_path
from pcnav.sim.recipes import u_trap
from pcnav.sim.world import load_world, validate

STEP = 0.08


@pytest.fixture(scope="module")
def m104():
    return load_world("worlds/M104.toml")


def summed(world, fp, starts=(2, 3, 4)):
    return sum(min_actions(world, world.starts[k - 1], fp, STEP) for k in starts)


def test_a_blocked_route_crosses_the_learnt_route_and_leaves_a_detour(m104):
    b = blocked_route(m104, 3, name="blocked")
    assert b.name == "blocked" and len(b.walls) == len(m104.walls) + 1
    wall = new_walls(m104, b)
    assert wall.shape == (1, 4) and not len(new_walls(b, m104))
    for fp in ROBOTS:
        validate(b, fp, STEP)  # every start still reaches the goal: a detour exists
        crossed = [crosses_any_wall(p[:-1], p[1:], wall).any()
                   for p in (optimal_path(m104, m104.starts[k - 1], fp, STEP) for k in (2, 3, 4))]
        assert sum(crossed) >= 2
        assert summed(b, fp) >= summed(m104, fp) + 8
    np.testing.assert_array_equal(blocked_route(m104, 3, name="blocked").walls, b.walls)
    assert not np.array_equal(blocked_route(m104, 5).walls, b.walls)


def test_an_opened_shortcut_removes_the_wall_that_shortens_the_route_most():
    a = u_trap(1)
    b = opened_shortcut(a, 0, name="shortcut")
    assert len(b.walls) == len(a.walls) - 1 and not len(new_walls(a, b))
    removed = new_walls(b, a)
    np.testing.assert_allclose(removed, np.asarray(a.walls)[:1])  # the U's bar
    for fp in ROBOTS:
        assert summed(b, fp) <= summed(a, fp) - 4
    check_pair(a, b)


def test_walls_listed_in_a_config_are_added_and_removed(m104):
    first = m104.walls[0]
    b = changed_world(m104, [[0.0, 0.0, 0.3, 0.0]], [first[[2, 3, 0, 1]] + 0.0005], "b")
    assert len(b.walls) == len(m104.walls) and b.source is None
    np.testing.assert_allclose(new_walls(m104, b), [[0.0, 0.0, 0.3, 0.0]])
    np.testing.assert_allclose(new_walls(b, m104), [first])
    with pytest.raises(WorldError, match=r"remove_walls\[0\] .*: no wall of M104 there"):
        changed_world(m104, [], [[0.0, 0.0, 0.3, 0.0]], "b")


def test_a_pair_keeps_its_arena_goal_and_walls_thickness(m104):
    import dataclasses

    check_pair(m104, changed_world(m104, [[0.0, 0.0, 0.3, 0.0]], [], "b"))
    with pytest.raises(WorldError, match="no change"):
        check_pair(m104, dataclasses.replace(m104, name="b"))
    for change, what in ((dict(arena=(-1.0, 1.1, -1.5, 1.5)), "arena"),
                         (dict(goal=np.array([0.4, 1.0])), "goal"),
                         (dict(wall_thickness=0.02), "wall_thickness")):
        other = dataclasses.replace(m104, name="b", walls=m104.walls[1:], **change)
        with pytest.raises(WorldError, match=f"b's {what} .* differs from M104's"):
            check_pair(m104, other)


def test_world_change_writes_both_worlds_of_a_pair(tmp_path, capsys):
    assert main(["world", "change", "blocked", "--world", "M104", "--seed", "3", "--name",
                 "blocked", "--out", str(tmp_path)]) == 0
    assert "blocked, 1 wall added, 0 removed" in capsys.readouterr().out
    a = load_world(tmp_path / "blocked-before.toml")
    b = load_world(tmp_path / "blocked.toml")
    assert a.name == "blocked-before" and b.name == "blocked"
    np.testing.assert_array_equal(a.walls, load_world("worlds/M104.toml").walls)
    np.testing.assert_allclose(b.walls, blocked_route(a, 3).walls)
    text = (tmp_path / "blocked.toml").read_text()
    assert text.startswith("# pcnav world file, made by: pcnav world change blocked --world "
                           "M104 --seed 3 --name blocked --out DIR\n")
    assert main(["world", "change", "shortcut", "--recipe", "u-trap", "--recipe-seed", "1",
                 "--seed", "0", "--name", "shortcut", "--out", str(tmp_path)]) == 0
    assert len(load_world(tmp_path / "shortcut.toml").walls) == 2
    refused(capsys, ["world", "change", "blocked", "--world", "M104", "--seed", "3", "--name",
                     "no/name", "--out", str(tmp_path)], "--name 'no/name'")
    refused(capsys, ["world", "change", "blocked", "--world", "M104", "--seed", "3", "--name",
                     "x", "--out", str(tmp_path / "nowhere")], "no such folder")
