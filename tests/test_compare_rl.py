"""``pcnav compare-rl`` (pcnav.studies.compare_rl, rl_agent, compare_rl_report): the start
schedule, the rollout split, scoring a known trajectory, seeded reproducibility, the
whole study on a tiny budget on the shared backend and unit store (tabulated, drawn,
its config read once, resumed after SIGKILL, the same on 1 or 2 workers or Dask) and its bad
input. Needs the rl extra, which CI installs (.ci/run)."""

import builtins
import contextlib
import csv
import dataclasses
import io
import os
import signal
import sqlite3
import subprocess
import sys
import tempfile
import time

import numpy as np
import psutil
import pytest
from sweep_helpers import TINY_CONFIG, refused, without_seconds, write_tiny_experiment

pytest.importorskip("sb3_contrib")

from pcnav.cli.main import main  # noqa: E402
from pcnav.config import load_config  # noqa: E402
from pcnav.errors import ConfigError  # noqa: E402
from pcnav.experiment.trial import Session  # noqa: E402
from pcnav.experiment.units import UnitStore  # noqa: E402
from pcnav.studies import rl_agent  # noqa: E402
from pcnav.studies.compare_rl import ppo_unit  # noqa: E402
from pcnav.studies.compare_rl_units import Unit, load_study, plan_units  # noqa: E402

RL_SECTION = """
[rl]
seeds = 2
steps = 256
eval_every = 128
eval_episodes = 2
n_envs = 2
n_steps = 64
"""


TINY_STUDY = TINY_CONFIG.replace("budgets = [0, 1000]", "budgets = [1000]").replace(
    "trials = 3", "trials = 2") + RL_SECTION
"""The tiny experiment of tests/sweep_helpers.py, one budget, with an [rl] section: 10
units (2 reruns of pcnav's trials; per seed: starts 2-4 and a random-start run)."""

UNITS = 2 + 2 * (3 + 1)


@pytest.fixture
def tiny(tmp_path):
    return write_tiny_experiment(tmp_path, TINY_STUDY)


def world_path(config):
    return load_config(config, study="rl").protocol.worlds[0]


def test_the_start_schedule_runs_its_segments_in_order_and_truncates_at_their_ends(tiny):
    cfg = load_config(tiny, study="rl")
    env = rl_agent.make_env(world_path(tiny), cfg, [(1, 3), (2, 2), (3, 1)])
    episodes = []
    for _ in range(3):
        _, info = env.reset()
        ended = []
        for _ in range(4):
            *_, terminated, truncated, _ = env.step(int(np.argmax(env.unwrapped.action_masks())))
            ended.append(terminated or truncated)
            if ended[-1]:
                break
        episodes.append((info["start"], ended))
    env.close()
    # 3 steps from start 1, 2 from start 2, then start 3 on and on (the goal is far).
    assert episodes == [(1, [False, False, True]), (2, [False, True]), (3, [False] * 4)]


def test_a_budget_is_spent_in_equal_rollouts_and_shared_between_environments():
    assert rl_agent.rollout_length(447, 2, 2048) == 224
    assert rl_agent.rollout_length(5000, 2, 2048) == 1250
    assert rl_agent.rollout_length(8192, 2, 2048) == 2048
    assert rl_agent.split_segments([(1, 447), (2, 40)], 2) == [[(1, 224), (2, 20)],
                                                               [(1, 223), (2, 20)]]


def test_actions_of_probability_zero_are_never_drawn():
    probabilities = np.array([[0.0, 0.5, 0.0, 0.5, 0, 0, 0, 0], [0, 0, 0, 0, 0, 0, 0, 1.0]])
    rng = np.random.default_rng(0)
    drawn = np.array([rl_agent.sample_actions(probabilities, rng) for _ in range(500)])
    assert set(drawn[:, 0]) == {1, 3} and set(drawn[:, 1]) == {7}


def scripted(actions):
    """A policy that takes ``actions`` in order, whatever it sees."""
    taken = iter(actions)

    def probabilities(obs, masks):
        rows = np.zeros((len(obs), 8))
        rows[:, next(taken)] = 1.0
        return rows
    return probabilities


def test_a_known_trajectory_scores_its_hand_computed_extra_step_ratio(tiny):
    cfg = load_config(tiny, study="rl")
    path = world_path(tiny)
    session = Session(cfg)
    route = session.optimal_paths(path)[1]  # from start 2
    optimal = session.optimal_actions(path)[1]
    headings = np.degrees(np.arctan2(*np.diff(route, axis=0).T[::-1]))
    shortest = [int(round(h / 45)) % 8 for h in headings]
    env = rl_agent.make_env(path, cfg)
    rng = np.random.default_rng(0)
    assert rl_agent.score(scripted(shortest), [env], 2, rng) == [optimal]
    # East, back west, then the shortest route: 2 extra actions.
    actions = rl_agent.score(scripted([0, 4] + shortest), [env], 2, rng)
    assert rl_agent.extra_step_ratios(actions, optimal) == [pytest.approx(2 / optimal)]
    # Always east: capped at protocol.max_actions (60).
    actions = rl_agent.score(scripted([0] * 60), [env], 2, rng)
    assert rl_agent.extra_step_ratios(actions, optimal) == [pytest.approx(60 / optimal - 1)]
    env.close()
    session.close()


def test_the_same_seed_gives_the_same_numbers(tiny):
    cfg, rl = load_study(tiny)
    path = world_path(tiny)
    optimal = Session(cfg).optimal_actions(path)
    first, again = (ppo_unit(cfg, rl, path, Unit("tiny", "same-experience", 3, 0), optimal,
                             [150, 60]) for _ in range(2))
    assert first["budget"] == 210 and 210 <= first["env_steps"] < 210 + 2 * 2  # 2 rollouts
    assert first["gradient_steps"] > 0
    assert without_cpu(first) == without_cpu(again)
    runs = [ppo_unit(cfg, rl, path, Unit("tiny", "random-start", 0, seed), optimal)
            for seed in (0, 0, 1)]
    assert without_cpu(runs[0]) == without_cpu(runs[1]) != without_cpu(runs[2])
    assert [p["env_steps"] for p in runs[0]["curve"]] in ([128], [128, 256])
    assert set(runs[0]["curve"][0]["ratios"]) == {"2", "3", "4"}
    fixed = ppo_unit(cfg, rl, path, Unit("tiny", "fixed-start", 3, 0), optimal)
    assert [set(p["ratios"]) for p in fixed["curve"]][0] == {"3"}  # scored where it trains


def test_training_writes_nothing_outside_the_results(tiny, tmp_path, monkeypatch):
    """SB3's default logger makes an empty $TMPDIR/SB3-<time> folder at every learn()."""
    temp = tmp_path / "temp"
    temp.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(temp))
    cfg, rl = load_study(tiny)
    path = world_path(tiny)
    ppo_unit(cfg, rl, path, Unit("tiny", "random-start", 0, 0), Session(cfg).optimal_actions(path))
    assert list(temp.iterdir()) == []


def compare(config, out, *flags):
    return main(["compare-rl", str(config), "--out", str(out), "--no-progress", *flags])


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """An uninterrupted study with one worker (in this process), counting how often its
    config file is read."""
    folder = tmp_path_factory.mktemp("reference")
    config = write_tiny_experiment(folder, TINY_STUDY)
    reads = []
    real_open = io.open

    def counted_open(file, *args, **kwargs):  # (Path.open and read_text come here too)
        if isinstance(file, str | os.PathLike) and os.path.realpath(file) == str(
                config.resolve()):
            reads.append(args[0] if args else kwargs.get("mode", "r"))
        return real_open(file, *args, **kwargs)

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(io, "open", counted_open)
        patch.setattr(builtins, "open", counted_open)
        assert compare(config, folder / "out", "--workers", "1") == 0
    return config, folder / "out", reads


def stored(out):
    """Unit name -> (what it is, its result) of every unit stored in ``out``."""
    with UnitStore.read(out / "units.sqlite") as store:
        return {u.name: (u.unit, u.result) for u in store.results()}


def without_cpu(value):
    if isinstance(value, dict):
        return {k: without_cpu(v) for k, v in value.items() if not k.endswith("cpu")}
    if isinstance(value, list | tuple):
        return [without_cpu(v) for v in value]
    return value


def table_without_cpu(out):
    """compare_rl.csv without its CPU-time columns."""
    with (out / "compare_rl.csv").open() as handle:
        return [{k: v for k, v in row.items() if not k.startswith("cpu")}
                for row in csv.DictReader(handle)]


def same_results(out, expected):
    assert without_cpu(stored(out)) == without_cpu(stored(expected))
    assert table_without_cpu(out) == table_without_cpu(expected)
    assert without_seconds(out / "pcnav" / "episodes.csv") == \
        without_seconds(expected / "pcnav" / "episodes.csv")


def test_the_study_writes_its_table_and_figure_from_its_stores(reference):
    _, out, _ = reference
    units = stored(out)
    assert len(units) == UNITS and units["tiny_pcnav_0_0"][0] == {
        "maze": "tiny", "protocol": "pcnav", "start": 0, "seed": 0}
    result = units["tiny_pcnav_0_0"][1]
    assert len(result["replay_cpu"]) == 3 and result["replay_events"] == [1000] * 3
    table = (out / "compare_rl.md").read_text()
    assert "**tiny**" in table and "PPO same-experience" in table and "pcnav" in table
    rows = (out / "compare_rl.csv").read_text().splitlines()
    assert len(rows) == 1 + 3 * 3 and rows[0].startswith("maze,start,protocol")
    assert (out / "compare_rl.png").stat().st_size > 10_000
    assert not (out / "units").exists()  # no store of its own beside the shared ones
    with sqlite3.connect(out / "pcnav" / "results.sqlite") as db:  # pcnav's, a plain sweep
        assert db.execute("SELECT COUNT(*) FROM trials").fetchone()[0] == 2


def test_the_config_file_is_read_once(reference):
    _, _, reads = reference
    assert len(reads) == 1, reads


def test_rerunning_runs_nothing_and_another_rl_section_is_refused(reference, capsys):
    config, out, _ = reference
    before = stored(out)
    capsys.readouterr()
    assert compare(config, out) == 0  # everything stored: nothing reruns
    printed = capsys.readouterr().out
    assert f"0 of {UNITS} compare-rl units to run" in printed
    assert stored(out) == before
    assert compare(config, out, "--tables-only") == 0
    # Another [rl] (a longer cap) does not mix with these units, nor runs anything.
    refused(capsys, ["compare-rl", str(config), "--out", str(out), "--steps", "512"],
            "units.sqlite: holds units run under another config (rl.steps is 256 there, "
            "512 here)")
    assert stored(out) == before


def test_two_workers_give_the_same_results(reference, tmp_path):
    config, out, _ = reference
    assert compare(config, tmp_path / "two", "--workers", "2") == 0
    same_results(tmp_path / "two", out)


def test_a_dask_cluster_gives_the_same_results(reference, tmp_path, capsys):
    from distributed import LocalCluster

    config, out, _ = reference
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:
        assert compare(config, tmp_path / "dask", "--scheduler", cluster.scheduler_address) == 0
        address = cluster.scheduler_address
    printed = capsys.readouterr().out
    # pcnav's sweep and the units both ran there.
    assert f"trials to run on Dask scheduler {address}" in printed
    assert f"compare-rl units to run on Dask scheduler {address}" in printed
    same_results(tmp_path / "dask", out)


def stored_units(database):
    try:
        with sqlite3.connect(f"file:{database}?mode=ro", uri=True, timeout=0.1) as db:
            return db.execute("SELECT COUNT(*) FROM units").fetchone()[0]
    except sqlite3.OperationalError:  # not created yet, or mid-write
        return 0


def test_a_study_whose_parent_is_killed_resumes_to_the_same_results(reference, tmp_path):
    config, out, _ = reference
    killed = tmp_path / "killed"
    process = subprocess.Popen(
        [sys.executable, "-m", "pcnav", "compare-rl", str(config), "--out", str(killed),
         "--workers", "2", "--no-progress"],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True)
    parent = psutil.Process(process.pid)
    try:
        deadline = time.monotonic() + 120
        while stored_units(killed / "units.sqlite") == 0:
            assert process.poll() is None, process.communicate()[1].decode()
            assert time.monotonic() < deadline, "timed out"
            time.sleep(0.01)
        family = parent.children(recursive=True)
        process.send_signal(signal.SIGKILL)  # the parent alone: its workers die with it
        _, err = process.communicate(timeout=30)
        _, alive = psutil.wait_procs(family, timeout=10)
        assert alive == [], f"left behind: {alive}"
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(process.pid, signal.SIGKILL)
    assert process.returncode == -signal.SIGKILL, err.decode()
    kept = stored(killed)  # whole units only (each checked against its checksum)
    assert 1 <= len(kept) < UNITS
    assert not (killed / "compare_rl.csv").exists()
    assert compare(config, killed, "--workers", "1") == 0
    assert {name: stored(killed)[name] for name in kept} == kept  # not rerun
    same_results(killed, out)


def test_the_tables_go_only_into_a_folder_of_pcnavs(tiny, tmp_path, capsys):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.md").write_text("the user's\n")
    refused(capsys, ["compare-rl", str(tiny), "--out", str(mine), "--tables-only"],
            f"--out {mine}", "notes.md")
    assert sorted(p.name for p in mine.iterdir()) == ["notes.md"]


@pytest.mark.parametrize("flags, expected", [
    (["--seeds", "0"], "rl.seeds: must be >= 1"),
    (["--seeds", "x"], "--seeds 'x': not an integer"),
    (["--seeds", "3"], "more than protocol.trials = 2"),
    (["--steps", "100"], "rl.eval_every: 128 must be a multiple"),
    (["--workers", "0"], "--workers 0: must be >= 1"),
    (["--world", "nowhere.toml"], "nowhere.toml"),
])
def test_bad_input_is_one_line_and_exit_2(tiny, tmp_path, capsys, flags, expected):
    out = tmp_path / "out"
    assert main(["compare-rl", str(tiny), "--out", str(out), "--no-progress", *flags]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and expected in err, err
    assert not out.exists()


def test_every_unit_is_planned_once(tiny):
    cfg, rl = load_study(tiny)
    units = plan_units(cfg, rl, {"tiny": 4})
    assert len(units) == len(set(units)) == 2 + 2 * (3 + 1)
    fixed = plan_units(cfg, dataclasses.replace(rl, fixed_starts=[2, 4]), {"tiny": 4})
    assert len(fixed) == len(units) + 2 * 2
    assert {u.start for u in fixed if u.protocol == "fixed-start"} == {2, 4}


def test_the_rl_section_is_checked_like_any_section(tiny):
    cfg, rl = load_study(tiny, ["rl.seeds=1", "protocol.trials=1", ("rl", "steps", 256)])
    assert (rl.seeds, rl.steps, cfg.protocol.trials) == (1, 256, 1)  # --set reaches [rl]
    with pytest.raises(ConfigError, match=r"tiny.toml: rl.seed: unknown key"):
        load_study(tiny, ["rl.seed=1"])
    tiny.write_text(tiny.read_text() + "bogus = 1\n")
    with pytest.raises(ConfigError, match=r"tiny.toml: rl.bogus: unknown key"):
        load_study(tiny)
    assert load_config(tiny, study="rl").protocol.budgets == [1000]
    with pytest.raises(ConfigError, match=r"tiny.toml: \[rl\] is read by pcnav compare-rl only"):
        load_config(tiny)  # pcnav run, pcnav config, ...
    cfg, rl = load_study("compare_rl")  # the bundled study
    assert cfg.protocol.budgets == [16_000_000] and rl.steps % rl.eval_every == 0
