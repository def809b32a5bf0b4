"""Structured worlds (pcnav.sim.recipes): seeded, valid for both robots, as described."""

import numpy as np
import pytest

from pcnav.cli.main import main
from pcnav.config import RobotConfig, footprint_of
from pcnav.errors import WorldError
from pcnav.sim.planner import min_actions
from pcnav.sim.recipes import large, rooms, serpentine, u_trap
from pcnav.sim.world import load_world, save_world

POINT = footprint_of(RobotConfig(shape="point"))
BODY = footprint_of(RobotConfig(shape="body"))


def same(a, b):
    return all(np.array_equal(getattr(a, k), getattr(b, k)) for k in ("walls", "starts", "goal"))


@pytest.mark.parametrize("recipe", [rooms, serpentine, u_trap])
def test_a_recipe_is_seeded_and_valid_for_both_robots(recipe, tmp_path):
    world = recipe(5)
    assert same(world, recipe(5)) and not same(world, recipe(6))
    assert len(world.starts) == 4 and world.arena == (-1.1, 1.1, -1.5, 1.5)
    for fp in (POINT, BODY):
        assert all(min_actions(world, s, fp) > 0 for s in world.starts)
    save_world(world, tmp_path / "w.toml")
    assert same(load_world(tmp_path / "w.toml"), world)


def test_rooms_are_joined_by_one_door_per_edge_of_a_spanning_tree():
    world = rooms(2, scale=2, shape=(3, 3))
    assert world.arena == (-2.2, 2.2, -3.0, 3.0)
    # 12 walls between the 9 rooms: the 8 of a spanning tree have a door (two pieces).
    assert len(world.walls) == 8 * 2 + 4
    pieces = np.linalg.norm(world.walls[:, 2:] - world.walls[:, :2], axis=1)
    whole = {4.4 / 3, 2.0}  # room widths and heights
    assert sum(any(np.isclose(p, w) for w in whole) for p in pieces) == 4


def test_a_serpentine_alternates_and_leads_from_every_start_up_to_the_goal():
    world = serpentine(3)
    heights = np.linspace(-1.5, 1.5, 6)[1:-1]
    np.testing.assert_allclose(world.walls[:, 1], heights)
    sides = np.isclose(np.minimum(world.walls[:, 0], world.walls[:, 2]), -1.1)
    assert list(sides[1:]) == list(~sides[:-1])  # alternately from the west and east
    openings = 2.2 - np.abs(world.walls[:, 2] - world.walls[:, 0])
    assert ((openings >= 0.4) & (openings <= 0.6)).all()
    assert world.goal[1] > heights[-1]
    corridor = np.searchsorted(heights, world.starts[:, 1])
    assert list(corridor) == [3, 2, 1, 0]  # one start per corridor below the goal's
    moves = [min_actions(world, s, POINT) for s in world.starts]
    assert moves == sorted(moves) and moves[-1] > 60


def test_a_u_trap_cups_the_starts_below_the_goal():
    world = u_trap(4)
    bar, left, right = world.walls
    assert bar[1] == bar[3] == left[1] == right[1] and left[3] < bar[1] and right[3] < bar[1]
    assert (world.starts[:, 0] > bar[0]).all() and (world.starts[:, 0] < bar[2]).all()
    assert (world.starts[:, 1] < bar[1]).all() and world.goal[1] > bar[1]
    straight = np.linalg.norm(world.goal - world.starts, axis=1) / 0.08
    moves = [min_actions(world, s, POINT) for s in world.starts]
    assert (np.array(moves) > straight).all()  # the straight way is blocked


def test_a_large_arena_holds_many_walls():
    world = large(1)
    assert world.arena == (-2.2, 2.2, -3.0, 3.0) and len(world.walls) == 80
    assert all(min_actions(world, s, BODY) > 0 for s in world.starts)


def test_bad_requests_are_world_errors():
    with pytest.raises(WorldError, match="--scale must be > 0"):
        rooms(1, scale=0)
    with pytest.raises(WorldError, match="--seed must be >= 0"):
        serpentine(-1)
    with pytest.raises(WorldError, match="320 walls: a world file holds at most 250"):
        large(1, scale=4)


def test_the_command_writes_a_recipe(tmp_path, capsys):
    out = tmp_path / "u.toml"
    assert main(["world", "recipe", "u-trap", "--seed", "4", "--out", str(out)]) == 0
    assert out.read_text().startswith(
        "# pcnav world file, made by: pcnav world recipe u-trap --seed 4\n")
    assert same(load_world(out), u_trap(4))
    assert main(["world", "recipe", "rooms", "--walls", "3", "--seed", "1", "--out",
                 str(tmp_path / "r.toml")]) == 2
    assert "rooms has no wall count" in capsys.readouterr().err
    assert not (tmp_path / "r.toml").exists()
