"""The change protocol and study (issue 28): a trial that learns on world A and goes on in
world B. The scene swap leaves the learner untouched and the mask sees B's walls at once;
episodes after the change are scored against B's optimum; stale connections are counted
on a hand-built path matrix; the study resumes and gives the same results on 1 or 2
workers; bad input is one line, exit 2, before anything is written."""

import csv
import sqlite3
from pathlib import Path

import numpy as np
import pytest
from sweep_helpers import TINY_WORLD, refused

from pcnav.cli.main import main
from pcnav.config import load_config
from pcnav.core.change import adopt_walls, stale_connections
from pcnav.core.path_matrix import PathMatrix
from pcnav.core.place_cells import PlaceCells
from pcnav.experiment.change import cycled, run_change_trial
from pcnav.experiment.trial import Session, TrialRun
from pcnav.experiment.units import UnitStore
from pcnav.sim.planner import min_actions

NEW_WALL = [-0.05, 0.17, 0.5, 0.17]
"""Across the tiny world's way from starts 2 and 4 to the goal, a detour round its west end."""

BLOCKED_WORLD = TINY_WORLD.replace('name = "tiny"', 'name = "tiny-blocked"').replace(
    "walls = [[-0.2, -0.1, 0.2, -0.1]]", f"walls = [[-0.2, -0.1, 0.2, -0.1], {NEW_WALL}]")

STUDY = """\
[protocol]
worlds = ["worlds/tiny.toml"]
budgets = [1000]
trials = 2
max_actions = 60

[change]
worlds = ["worlds/tiny_blocked.toml"]
before = 2
after = 3
strategies = ["none", "path-matrix"]
familiarity = [false]

[place_cells]
columns = 10
rows = 10
radius = 0.16

[robot]
motion = "kinematic"
shape = "point"
"""

UNITS = 2 + 2 * 2
"""none (budget 0) and path-matrix with O_ij kept and recomputed, 2 trials each."""


def write_study(folder, config=STUDY):
    (folder / "worlds").mkdir(parents=True, exist_ok=True)
    (folder / "worlds" / "tiny.toml").write_text(TINY_WORLD)
    (folder / "worlds" / "tiny_blocked.toml").write_text(BLOCKED_WORLD)
    path = folder / "change.toml"
    path.write_text(config)
    return path


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    folder = tmp_path_factory.mktemp("tiny")
    config = write_study(folder)
    cfg = load_config(None, [
        ("place_cells", "columns", 10), ("place_cells", "rows", 10),
        ("robot", "motion", "kinematic"), ("robot", "shape", "point"),
        ("protocol", "max_actions", 60)])
    session = Session(cfg)
    yield session, str(folder / "worlds" / "tiny.toml"), str(folder / "worlds" /
                                                            "tiny_blocked.toml"), config
    session.close()


# --- the path matrix at the change ------------------------------------------------------

def hand_built():
    """Three cells in a row, 0.2 m apart, every pair a candidate, with chosen strengths."""
    cells = PlaceCells(np.array([[0.0, 0.0], [0.2, 0.0], [0.4, 0.0]]), np.full(3, 0.16), 0.001)
    arena = np.array([[-1, -1, 1, -1], [1, -1, 1, 1], [1, 1, -1, 1], [-1, 1, -1, -1]], float)
    matrix = PathMatrix(cells, arena, 0.12)
    strengths = {(0, 1): 1.0, (1, 0): -0.5, (1, 2): 0.5, (2, 1): 2e-5, (0, 2): 0.3,
                 (2, 0): 0.2}
    for (i, j), c in strengths.items():
        matrix.values[np.flatnonzero((matrix.rows == i) & (matrix.indices == j))] = c
    return cells, arena, matrix


def strength(matrix, i, j):
    return float(matrix.values[(matrix.rows == i) & (matrix.indices == j)][0])


def test_stale_connections_are_counted_on_a_hand_built_case():
    cells, _, matrix = hand_built()
    assert len(matrix.values) == 6  # every ordered pair of the three cells
    across = np.array([[0.3, -0.1, 0.3, 0.1]])  # between cells 1 and 2
    # Crossing it: 1 -> 2 (0.5), 2 -> 1 (2e-5, not above T = 1e-4), 0 -> 2 and 2 -> 0.
    assert stale_connections(matrix, cells, across, 1e-4) == 3
    assert stale_connections(matrix, cells, across, 0.25) == 2  # 0.5 and 0.3
    # A wall ending on the segment 0 -> 1 touches it, crossing nothing (the inhibitor's rule).
    assert stale_connections(matrix, cells, np.array([[0.1, 0.0, 0.1, 0.3]]), 1e-4) == 0
    assert stale_connections(matrix, cells, np.empty((0, 4)), 1e-4) == 0  # a shortcut
    # The variant 'recompute': O_ij from B's walls, the pairs through the new wall zeroed.
    assert adopt_walls(matrix, cells, np.vstack([hand_built()[1], across]), across, 0.0,
                       across) == 4
    assert strength(matrix, 0, 1) == 1.0 and strength(matrix, 1, 0) == -0.5
    assert strength(matrix, 1, 2) == strength(matrix, 0, 2) == 0.0
    assert stale_connections(matrix, cells, across, 0.0) == 0
    assert not matrix.inhibitor[(matrix.rows == 1) & (matrix.indices == 2)].any()
    # A matrix learnt without inhibitor (Johnson-Redish) keeps none, the pairs zeroed once.
    cells, _, jr = hand_built()
    assert adopt_walls(jr, cells, across, across, 0.0, across, inhibited=False) == 4
    assert jr.inhibitor.all() and strength(jr, 0, 1) == 1.0 and strength(jr, 2, 0) == 0.0


# --- the protocol -----------------------------------------------------------------------

def test_the_scene_swap_leaves_the_learner_untouched_and_the_mask_sees_the_wall(tiny):
    session, a_path, b_path, _ = tiny
    run = TrialRun(session, a_path, 1000, 0)
    run.episode(0)
    run.replay()
    learner, matrix, cells, rng = run.learner, run.path_matrix, run.cells, run.rng
    before = (learner.V.copy(), learner.Q.copy(), matrix.values.copy(),
              matrix.inhibitor.copy(), rng.bit_generator.state, run.sim_rng.bit_generator.state)
    world_b = session.world(b_path)
    run.sim.reset((0.2, 0.1))
    assert run.sim.action_mask()[2]  # north, toward the goal, is free in A
    run.change_world(world_b, [60] * 4)
    assert run.learner is learner and run.path_matrix is matrix and run.cells is cells
    assert run.rng is rng
    after = (learner.V, learner.Q, matrix.values, matrix.inhibitor, rng.bit_generator.state,
             run.sim_rng.bit_generator.state)
    for x, y in zip(before, after, strict=True):
        assert x == y if isinstance(x, dict) else np.array_equal(x, y)
    assert run.world is world_b and run.sim.world is world_b
    assert len(run.sim.scene.walls) == len(world_b.segments())
    run.sim.reset((0.2, 0.1))
    assert not run.sim.action_mask()[2]  # the new wall, 7 cm north, at once
    # The next trial on A finds A's walls again.
    again = TrialRun(session, a_path, 1000, 1)
    assert again.sim.world is session.world(a_path)
    again.sim.reset((0.2, 0.1))
    assert again.sim.action_mask()[2]


def test_episodes_after_the_change_are_scored_against_the_optimum_of_b(tiny):
    session, a_path, b_path, _ = tiny
    world_a, world_b = session.world(a_path), session.world(b_path)
    m_a = [min_actions(world_a, s, session.footprint) for s in world_a.starts]
    m_b = [min_actions(world_b, s, session.footprint) for s in world_b.starts]
    assert m_b[1] > m_a[1] and m_b[3] > m_a[3]  # starts 2 and 4 must go round the new wall
    runs = {inhibitor: run_change_trial(session, a_path, world_b, 1000, 0,
                                        before=cycled([1, 2, 3, 4], 4),
                                        after=cycled([2, 3, 4], 4), inhibitor=inhibitor)
            for inhibitor in ("keep", "recompute")}
    episodes = runs["keep"]["episodes"]
    assert [e["start"] for e in episodes] == [1, 2, 3, 4, 2, 3, 4, 2]
    assert [e["since_change"] for e in episodes] == [0, 0, 0, 0, 1, 2, 3, 4]
    assert [e["world"] for e in episodes] == ["tiny"] * 4 + ["tiny-blocked"] * 4
    for e in episodes:
        m = (m_b if e["since_change"] else m_a)[e["start"] - 1]
        assert e["optimal_actions"] == m
        assert e["extra_step_ratio"] == pytest.approx(e["actions"] / m - 1)
    assert len(runs["keep"]["replay_events"]) == 7
    # Both rules share everything up to the change (one trial's seeds); recompute then
    # forgets the connections through the new wall, keep carries them into episode 5.
    keep, recompute = runs["keep"], runs["recompute"]
    for name in ("actions", "stale_connections"):
        assert [e[name] for e in keep["episodes"][:4]] == \
            [e[name] for e in recompute["episodes"][:4]]
    assert keep["stale_at_change"] == recompute["stale_at_change"] > 0
    assert keep["episodes"][4]["stale_connections"] == keep["stale_at_change"]
    assert recompute["episodes"][4]["stale_connections"] == 0 and recompute["zeroed"] > 0
    assert keep["zeroed"] == 0


# --- the study --------------------------------------------------------------------------

def change(config, out, *flags):
    return main(["change", str(config), "--out", str(out), "--no-progress", *flags])


@pytest.fixture(scope="module")
def reference(tiny):
    config = tiny[3]
    out = config.parent / "out"
    assert change(config, out, "--workers", "1") == 0
    return config, out


def stored(out):
    with UnitStore.read(out / "units.sqlite") as store:
        return {u.name: (u.unit, without_seconds(u.result)) for u in store.results()}


def without_seconds(value):
    if isinstance(value, dict):
        return {k: without_seconds(v) for k, v in value.items() if "seconds" not in k}
    if isinstance(value, list):
        return [without_seconds(v) for v in value]
    return value


def test_the_study_writes_its_table_csv_and_figure(reference):
    _, out = reference
    units = stored(out)
    assert len(units) == UNITS
    with (out / "change.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert list(rows[0])[:9] == ["change", "strategy", "budget", "trial", "episode_since_change",
                                 "extra_step_ratio", "capped", "contacts", "stale_connections"]
    assert len(rows) == UNITS * 3 and {r["change"] for r in rows} == {"tiny-blocked"}
    assert {(r["strategy"], r["budget"]) for r in rows} == {("none", "0"),
                                                            ("path-matrix", "1000")}
    assert {r["episode_since_change"] for r in rows} == {"1", "2", "3"}
    table = (out / "change.md").read_text()
    assert "**tiny-blocked**" in table and "path-matrix, O_ij recomputed" in table
    assert (out / "figures" / "change.png").stat().st_size > 10_000
    assert not (out / "change.png").exists()


def test_rerunning_runs_only_the_missing_units_and_gives_the_same_results(reference, tmp_path,
                                                                        capsys):
    config, out = reference
    resumed = tmp_path / "resumed"
    assert change(config, resumed, "--workers", "1", "--trials", "1") == 0
    with sqlite3.connect(resumed / "units.sqlite") as db:  # as a killed run leaves it
        db.execute("DELETE FROM units WHERE name LIKE '%_none_%'")
    capsys.readouterr()
    assert change(config, resumed, "--workers", "1") == 0
    assert f"{UNITS - 2} of {UNITS} change units to run" in capsys.readouterr().out
    assert stored(resumed) == stored(out)
    assert (resumed / "change.csv").read_text().splitlines()[1:] != []


def test_two_workers_give_the_same_results(reference, tmp_path):
    config, out = reference
    assert change(config, tmp_path / "two", "--workers", "2") == 0
    assert stored(tmp_path / "two") == stored(out)
    one, two = ((p / "change.csv").read_text() for p in (out, tmp_path / "two"))
    assert one == two


def test_pcnav_run_and_pcnav_config_read_a_change_config(reference, capsys):
    config, out = reference
    capsys.readouterr()
    assert main(["run", str(config), "--out", str(out), "--no-progress"]) == 0
    printed = capsys.readouterr().out
    assert f"0 of {UNITS} change units to run" in printed and "change.csv" in printed
    assert main(["config", str(config)]) == 0
    printed = capsys.readouterr().out
    assert "[change]" in printed and "before = 2" in printed
    assert f'worlds = ["{config.parent / "worlds" / "tiny_blocked.toml"}"]' in printed


def test_another_config_is_refused_by_the_stored_units(reference, capsys):
    config, out = reference
    refused(capsys, ["change", str(config), "--out", str(out), "--set", "change.after=4"],
            "units.sqlite: holds units run under another config (change.after is 3 there, "
            "4 here)")


def test_bundled_worlds_are_named_by_their_files(tmp_path):
    from pcnav.studies.change_config import load_study

    config = tmp_path / "change.toml"
    config.write_text('[protocol]\nworlds = ["change/blocked-before"]\n[change]\n'
                      'worlds = ["change/blocked"]\n[robot]\nshape = "point"\n'
                      'motion = "kinematic"\n')
    _, study = load_study(config)
    (pair,) = study.pairs
    assert pair.name == "blocked" and pair.a.name == "blocked-before"
    for path in (pair.world_path, pair.world_b_path, *study.section.worlds):
        assert Path(path).is_absolute() and Path(path).is_file()


SEALED = ("[[0.05, 0.15, 0.35, 0.15], [0.35, 0.15, 0.35, 0.45], [0.35, 0.45, 0.05, 0.45], "
          "[0.05, 0.45, 0.05, 0.15]]")


@pytest.mark.parametrize("flags, expected", [
    (["--set", "change.before=0"], "change.before: the change after episode 0 lies outside "
                                   "the trial's 3 episodes"),
    (["--set", "change.after=0"], "change.after: the change after episode 2 lies outside"),
    (["--set", "change.starts_after=[5]"], "change.starts_after: start 5, but tiny-blocked "
                                           "has 4 starts"),
    (["--set", "change.worlds=[]", "--set", f"change.add_walls={SEALED}"],
     "change.add_walls, change.remove_walls: tiny with them: start 1 (0.38, -0.38) cannot "
     "reach the goal"),
    (["--set", "change.worlds=[]", "--set", "change.remove_walls=[[0, 0, 0.1, 0]]"],
     "remove_walls[0] [0.0, 0.0, 0.1, 0.0]: no wall of tiny there"),
    (["--set", "change.worlds=[]"], "change.worlds: no change"),
    (["--set", "protocol.budgets=[0]"], "protocol.budgets: path-matrix replays at the "
                                        "budgets above 0, and [0] has none"),
    (["--set", 'change.worlds=["worlds/tiny.toml"]'], "tiny has the walls of tiny: no change"),
    (["--set", 'change.worlds=["worlds/wide.toml"]'], "wide's arena [-0.6, 0.6, -0.5, 0.5] "
                                                      "differs from tiny's"),
    (["--set", 'change.worlds=["worlds/sealed.toml"]'], "sealed.toml: start 1 (0.38, -0.38) "
                                                        "cannot reach the goal"),
    (["--set", 'change.worlds=["a.toml", "b.toml"]'], "change.worlds: 2 worlds after the "
                                                      "change for 1 of protocol.worlds"),
    (["--strategy", "experience", "--set", "replay.bound_rule='shift'", "--set",
      "replay.actor_bound=10"], "change.strategies, change.familiarity: the variant experience:"
                                " replay.bound_rule, replay.strategy"),
])
def test_bad_input_is_one_line_exit_2_and_writes_nothing(tmp_path, capsys, flags, expected):
    config = write_study(tmp_path)
    worlds = tmp_path / "worlds"
    (worlds / "wide.toml").write_text(TINY_WORLD.replace('"tiny"', '"wide"').replace(
        "arena = [-0.5, 0.5", "arena = [-0.6, 0.6"))
    (worlds / "sealed.toml").write_text(TINY_WORLD.replace('"tiny"', '"sealed"').replace(
        "walls = [[-0.2, -0.1, 0.2, -0.1]]", f"walls = {SEALED}"))
    refused(capsys, ["change", str(config), "--out", str(tmp_path / "out"), *flags], expected)
    assert not (tmp_path / "out").exists()
