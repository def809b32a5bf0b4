"""Sweeps through the real ``pcnav run``: determinism across workers and Dask, resume
after SIGKILL, growing a sweep, refusing a different config."""

import contextlib
import os
import signal
import sqlite3
import subprocess
import sys
import time

import pytest
from sweep_helpers import TINY_CONFIG, without_seconds, write_tiny_experiment

from pcnav.cli.main import main

TRIALS = 3
TOTAL = 2 * TRIALS  # budgets 0 and 1000


def _run(config, out, *flags):
    return main(["run", str(config), "--out", str(out), "--no-progress", "--no-figures",
                 *flags])


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """An uninterrupted sweep with one worker (in this process)."""
    folder = tmp_path_factory.mktemp("reference")
    config = write_tiny_experiment(folder)
    assert _run(config, folder / "out", "--workers", "1") == 0
    return config, folder / "out"


def test_a_sweep_stores_every_trial_once(reference):
    _, out = reference
    db = sqlite3.connect(out / "results.sqlite")
    assert db.execute("SELECT COUNT(*) FROM trials").fetchone()[0] == TOTAL
    assert db.execute("SELECT COUNT(*) FROM episodes").fetchone()[0] == 4 * TOTAL
    assert db.execute("SELECT COUNT(*) FROM replays").fetchone()[0] == 3 * TOTAL
    lines = without_seconds(out / "episodes.csv")
    assert len(lines) == 1 + 4 * TOTAL
    assert lines[1].startswith("tiny,0,0,1,1,")  # world, budget, trial, episode, start


def test_two_workers_and_dask_give_the_same_episodes(reference, tmp_path):
    from distributed import LocalCluster

    config, out = reference
    expected = without_seconds(out / "episodes.csv")
    assert _run(config, tmp_path / "pool", "--workers", "2") == 0
    assert without_seconds(tmp_path / "pool" / "episodes.csv") == expected
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:
        assert _run(config, tmp_path / "dask", "--scheduler", cluster.scheduler_address) == 0
    assert without_seconds(tmp_path / "dask" / "episodes.csv") == expected
    assert (tmp_path / "dask" / "tiny.csv").read_text() == (out / "tiny.csv").read_text()


def test_a_sweep_killed_with_sigkill_resumes_to_the_same_results(reference, tmp_path):
    config, _ = reference
    # 24 trials, each with 3 x 1e6 replay events: the sweep outlives its first commit.
    trials = ["--trials", "12", "--budget", "0", "--budget", "1e6"]
    uninterrupted, killed = tmp_path / "uninterrupted", tmp_path / "killed"
    assert _run(config, uninterrupted, "--workers", "1", *trials) == 0
    database = killed / "results.sqlite"
    process = subprocess.Popen(
        [sys.executable, "-m", "pcnav", "run", str(config), "--out", str(killed), "--workers",
         "2", "--no-progress", "--no-figures", *trials],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True)
    stored, deadline = 0, time.monotonic() + 120
    try:
        while stored == 0 and process.poll() is None and time.monotonic() < deadline:
            time.sleep(0.01)
            try:
                with sqlite3.connect(f"file:{database}?mode=ro", uri=True, timeout=0.1) as db:
                    stored = db.execute("SELECT COUNT(*) FROM trials").fetchone()[0]
            except sqlite3.OperationalError:  # not created yet, or mid-write
                pass
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(process.pid, signal.SIGKILL)  # the sweep and its worker processes
        _, err = process.communicate()
    assert process.returncode == -signal.SIGKILL, err.decode()
    with sqlite3.connect(database) as db:
        stored = db.execute("SELECT COUNT(*) FROM trials").fetchone()[0]
        per_trial = db.execute("SELECT COUNT(*) FROM episodes GROUP BY world, budget, trial")
        assert {n for (n,) in per_trial} == {4}  # only whole trials
    assert 1 <= stored < 24
    assert not (killed / "episodes.csv").exists()
    assert _run(config, killed, "--workers", "1", *trials) == 0
    assert without_seconds(killed / "episodes.csv") == \
        without_seconds(uninterrupted / "episodes.csv")


def test_rerunning_skips_stored_trials_and_a_sweep_can_grow(reference, tmp_path, capsys):
    config, out = reference
    grown = tmp_path / "grown"
    assert _run(config, grown, "--workers", "1", "--trials", "2", "--budget", "0") == 0
    capsys.readouterr()
    assert _run(config, grown, "--workers", "1") == 0
    printed = capsys.readouterr().out
    assert f"{TOTAL - 2} of {TOTAL} trials to run" in printed
    assert without_seconds(grown / "episodes.csv") == without_seconds(out / "episodes.csv")
    assert _run(config, grown, "--workers", "1") == 0
    assert f"0 of {TOTAL} trials to run" in capsys.readouterr().out


def test_a_folder_of_another_config_is_refused(reference, capsys):
    config, out = reference
    before = (out / "episodes.csv").read_text()
    assert _run(config, out, "--set", "learning.alpha_v=0.3") == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "results.sqlite" in err and "learning.alpha_v is 0.4 there, 0.3 here" in err
    assert (out / "episodes.csv").read_text() == before


def test_a_world_changed_under_the_same_name_is_refused(reference, tmp_path, capsys):
    _, out = reference
    config = write_tiny_experiment(tmp_path, TINY_CONFIG)
    world = tmp_path / "worlds" / "tiny.toml"
    shorter = world.read_text().replace("[-0.2, -0.1, 0.2, -0.1]", "[-0.2, -0.1, 0.1, -0.1]")
    world.write_text(shorter)
    assert _run(config, out) == 2
    assert "world 'tiny'" in capsys.readouterr().err
