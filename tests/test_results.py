"""results.sqlite: whole trials in, whole trials out, deterministic export, refusals."""

import csv
import sqlite3

import numpy as np
import pytest

from pcnav.config import Config
from pcnav.experiment.records import (
    EPISODE_COLUMNS,
    EpisodeRecord,
    TrialResult,
    write_episodes_csv,
)
from pcnav.experiment.store import ResultsMismatchError, ResultStore, sweep_identity
from pcnav.sim.world import World


def _trial(world="M000", budget=0, trial=0, seed=1):
    """A hand-built trial: 4 episodes of 10 + k actions, optimum 5."""
    rng = np.random.default_rng(seed)
    episodes = []
    for k in range(4):
        actions = 10 + k + trial
        xy = rng.normal(size=(actions + 1, 2))
        episodes.append(EpisodeRecord(
            world=world, budget=budget, trial=trial, episode=k + 1, start=k + 1,
            actions=actions, optimal_actions=5, extra_step_ratio=actions / 5 - 1,
            reached_goal=k != 2, capped=k == 2, contacts=k, seconds=0.01 * k,
            true_xy=xy, odometry_xy=xy + 0.001))
    snapshot = {"value": rng.random(6), "greedy": np.arange(6) % 8,
                "strongest": np.array([1, 2, -1, 0, 5, 4]), "strength": rng.random(6)}
    return TrialResult(world=world, budget=budget, trial=trial, seed=1234 + trial,
                       episodes=episodes, replays=[{"events": budget, "seconds": 0.5}] * 3,
                       online_seconds=0.1, replay_seconds=1.5, snapshot=snapshot)


def _world(name="M000", walls=()):
    return World(name=name, arena=(-1.1, 1.1, -1.5, 1.5), walls=np.array(walls).reshape(-1, 4),
                 starts=np.array([[1.0, -1.4]]), goal=np.array([0.5, 1.0]), goal_radius=0.1,
                 wall_thickness=0.01)


CONFIG = Config().to_dict()


def test_a_trial_comes_back_whole(tmp_path):
    original = _trial(budget=1000, trial=3)
    with ResultStore.open(tmp_path / "r.sqlite", CONFIG) as store:
        store.add_trial(original, CONFIG)
        back = store.load_trial("M000", 1000, 3)
        assert store.trial_config("M000", 1000, 3) == CONFIG
    assert (back.seed, back.online_seconds, back.replay_seconds) == (1237, 0.1, 1.5)
    assert back.replays == original.replays
    for a, b in zip(back.episodes, original.episodes, strict=True):
        assert a.row() == b.row()
        np.testing.assert_array_equal(a.true_xy, b.true_xy)
        np.testing.assert_array_equal(a.odometry_xy, b.odometry_xy)
    assert back.snapshot.keys() == original.snapshot.keys()
    for name, array in original.snapshot.items():
        np.testing.assert_array_equal(back.snapshot[name], array)
        assert back.snapshot[name].dtype == array.dtype


def test_a_failing_trial_leaves_nothing_behind(tmp_path):
    bad = _trial(trial=1)
    bad.snapshot["value"] = np.array([object()])  # cannot be stored without pickle
    with ResultStore.open(tmp_path / "r.sqlite", CONFIG) as store:
        store.add_trial(_trial(trial=0), CONFIG)
        with pytest.raises(ValueError):
            store.add_trial(bad, CONFIG)
        assert store.stored_keys() == {("M000", 0, 0)}
        assert len(store.episode_rows()) == 4
        store.add_trial(_trial(trial=1), CONFIG)  # the store is still usable
        assert store.stored_keys() == {("M000", 0, 0), ("M000", 0, 1)}
    db = sqlite3.connect(tmp_path / "r.sqlite")
    assert db.execute("SELECT COUNT(*) FROM snapshots").fetchone()[0] == 8
    assert db.execute("SELECT COUNT(*) FROM replays").fetchone()[0] == 6


def test_rows_come_out_in_one_order_whatever_the_order_of_completion(tmp_path):
    keys = [("M104", 0, 1), ("M000", 16_000_000, 0), ("M000", 0, 1), ("M000", 0, 0)]
    with ResultStore.open(tmp_path / "r.sqlite", CONFIG) as store:
        for world, budget, trial in keys:
            store.add_trial(_trial(world, budget, trial), CONFIG)
        rows = store.episode_rows()
        only = store.episode_rows([("M000", 0, 1), ("M104", 0, 1)])
    order = [(r["world"], r["budget"], r["trial"], r["episode"]) for r in rows]
    assert order == sorted(order) and len(order) == 16
    assert {(r["world"], r["trial"]) for r in only} == {("M000", 1), ("M104", 1)}
    assert rows[2]["capped"] is True and rows[2]["reached_goal"] is False


def test_episodes_csv_has_the_columns_and_round_trips(tmp_path):
    with ResultStore.open(tmp_path / "r.sqlite", CONFIG) as store:
        store.add_trial(_trial(trial=0), CONFIG)
        rows = store.episode_rows()
    path = write_episodes_csv(rows, tmp_path / "episodes.csv")
    with path.open() as handle:
        reader = csv.DictReader(handle)
        assert tuple(reader.fieldnames) == EPISODE_COLUMNS
        records = list(reader)
    assert len(records) == 4
    assert records[2]["capped"] == "1" and records[2]["reached_goal"] == "0"
    assert float(records[1]["extra_step_ratio"]) == rows[1]["extra_step_ratio"] == 11 / 5 - 1
    assert records[3]["actions"] == "13" and records[3]["optimal_actions"] == "5"


def test_a_sweep_may_grow_but_not_change(tmp_path):
    path = tmp_path / "r.sqlite"
    with ResultStore.open(path, CONFIG) as store:
        store.add_trial(_trial(), CONFIG)
    grown = Config().replace("protocol", trials=7, budgets=[0], worlds=["a.toml"]).to_dict()
    ResultStore.open(path, grown).close()
    changed = Config().replace("learning", alpha_v=0.5).to_dict()
    with pytest.raises(ResultsMismatchError, match=r"learning\.alpha_v is 0\.4 there, 0\.5 here"):
        ResultStore.open(path, changed)
    seeded = Config().replace("protocol", seed=3).to_dict()
    with pytest.raises(ResultsMismatchError, match=r"protocol\.seed"):
        ResultStore.open(path, seeded)
    assert "trials" not in sweep_identity(CONFIG)["protocol"]
    assert sweep_identity(CONFIG)["protocol"]["max_actions"] == 4000


def test_a_folder_stored_before_a_config_key_existed_still_opens_at_its_default(tmp_path):
    path = tmp_path / "r.sqlite"
    older = Config().to_dict()
    del older["learning"]["inhibitor"]  # as results.sqlite files written before it existed
    with ResultStore.open(path, older) as store:
        store.add_trial(_trial(), older)
    ResultStore.open(path, CONFIG).close()  # the new key at its default: the same behaviour
    footprint = Config().replace("learning", inhibitor="footprint").to_dict()
    with pytest.raises(ResultsMismatchError, match=r"learning\.inhibitor missing"):
        ResultStore.open(path, footprint)


def test_a_store_with_no_trial_takes_a_new_config(tmp_path):
    """What a run that failed before its first trial left behind does not block a rerun."""
    path = tmp_path / "r.sqlite"
    with ResultStore.open(path, CONFIG) as store:
        store.check_world(_world(), "/a/M000.toml")
    changed = Config().replace("learning", alpha_v=0.5).to_dict()
    with ResultStore.open(path, changed) as store:
        store.check_world(_world(walls=[(0.0, 0.0, 0.5, 0.0)]), "/b/M000.toml")
        store.add_trial(_trial(), changed)
    with pytest.raises(ResultsMismatchError, match=r"learning\.alpha_v"):
        ResultStore.open(path, CONFIG)


def test_a_world_of_the_same_name_must_be_the_same_world(tmp_path):
    with ResultStore.open(tmp_path / "r.sqlite", CONFIG) as store:
        store.check_world(_world(), "/a/M000.toml")
        store.check_world(_world(), "/moved/M000.toml")  # same layout, another folder
        with pytest.raises(ResultsMismatchError, match="'M000'"):
            store.check_world(_world(walls=[0.0, 0.0, 0.25, 0.0]), "/b/M000.toml")


def test_a_file_that_is_not_a_results_database_is_refused(tmp_path):
    path = tmp_path / "r.sqlite"
    path.write_text("not a database, just text " * 100)
    with pytest.raises(ResultsMismatchError, match="not a results database"):
        ResultStore.open(path, CONFIG)
