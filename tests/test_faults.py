"""Faults a sweep survives: signals (stopped at once, workers with it, resumable), a second
sweep into the same folder, a reader that leaves, a folder that turns read-only, stored
trials changed behind pcnav's back, what a killed figure writer left."""

import contextlib
import os
import signal
import sqlite3
import struct
import subprocess
import sys
import time

import psutil
import pytest
from sweep_helpers import stored_tiny_run, without_seconds, write_tiny_experiment

from pcnav.cli.main import main
from pcnav.experiment.store import ResultStore
from pcnav.experiment.sweep import warn_if_long


def pcnav(*argv, **popen):
    """``pcnav argv`` in a new process group (its own session, as from a shell)."""
    return subprocess.Popen([sys.executable, "-m", "pcnav", *map(str, argv)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            start_new_session=True, **popen)


def wait_for(condition, process, timeout=120.0):
    deadline = time.monotonic() + timeout
    while not condition():
        assert process.poll() is None, process.communicate()[1].decode()
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.05)


def stored_trials(database):
    try:
        with sqlite3.connect(f"file:{database}?mode=ro", uri=True, timeout=0.1) as db:
            return db.execute("SELECT COUNT(*) FROM trials").fetchone()[0]
    except sqlite3.OperationalError:  # not created yet, or mid-write
        return 0


def run_quiet(config, out, *flags):
    return main(["run", str(config), "--out", str(out), "--no-progress", "--no-figures",
                 *flags])


@pytest.mark.parametrize("how", ["SIGINT to the group (Ctrl-C)", "SIGTERM to the group",
                                 "SIGTERM to pcnav", "SIGINT, one worker (the replay in pcnav)",
                                 "SIGTERM to pcnav, one worker"])
def test_a_signal_stops_a_huge_replay_at_once_and_the_folder_resumes(tmp_path, how):
    config = write_tiny_experiment(tmp_path)
    out = tmp_path / "out"
    workers = "1" if "one worker" in how else "2"
    process = pcnav("run", config, "--out", out, "--budget", "0", "--budget", "1e15",
                    "--trials", "1", "--workers", workers, "--no-figures", "--no-progress")
    parent = psutil.Process(process.pid)
    # RB = 0 is stored first or alongside; then only the 1e15-event replay is left.
    wait_for(lambda: stored_trials(out / "results.sqlite") == 1, process)
    time.sleep(1.0)  # well inside the replay phase
    family = [parent, *parent.children(recursive=True)]
    signum = signal.SIGINT if "SIGINT" in how else signal.SIGTERM
    assert process.poll() is None  # in a replay that no run ends: only the signal can
    if "group" in how or "SIGINT" in how:
        os.killpg(process.pid, signum)
    else:
        process.send_signal(signum)
    try:
        _, err = process.communicate(timeout=120)  # a hang guard: the events are checked
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(process.pid, signal.SIGKILL)
    err = err.decode()
    assert process.returncode == 128 + signum, err
    assert err.strip().splitlines()[-1].startswith(f"pcnav: stopped by {signum.name}"), err
    assert "Traceback" not in err and "leaked" not in err, err
    _, alive = psutil.wait_procs(family, timeout=5)
    assert alive == [], f"orphans: {alive}"
    assert stored_trials(out / "results.sqlite") == 1  # the stopped trial left nothing
    # The folder resumes: the sweep can grow or narrow in it (here: RB = 0 only).
    assert run_quiet(config, out, "--budget", "0", "--trials", "1", "--workers", "1") == 0
    with ResultStore(out / "results.sqlite") as store:
        assert store.stored_keys() == {("tiny", 0, 0)}


def test_sigterm_mid_sweep_resumes_to_the_results_of_an_uninterrupted_sweep(tmp_path):
    config = write_tiny_experiment(tmp_path)
    trials = ("--trials", "10", "--budget", "0", "--budget", "1e6")  # outlives a commit
    uninterrupted, stopped = tmp_path / "uninterrupted", tmp_path / "stopped"
    assert run_quiet(config, uninterrupted, "--workers", "1", *trials) == 0
    process = pcnav("run", config, "--out", stopped, "--workers", "2", "--no-progress",
                    "--no-figures", *trials)
    wait_for(lambda: stored_trials(stopped / "results.sqlite") > 0, process)
    process.send_signal(signal.SIGTERM)
    _, err = process.communicate(timeout=30)
    assert process.returncode == 143 and "Traceback" not in err.decode(), err.decode()
    assert 0 < stored_trials(stopped / "results.sqlite") < 20
    assert run_quiet(config, stopped, "--workers", "1", *trials) == 0
    assert without_seconds(stopped / "episodes.csv") == \
        without_seconds(uninterrupted / "episodes.csv")


def test_a_second_sweep_into_a_held_folder_is_refused_at_once(tmp_path, capsys):
    config = write_tiny_experiment(tmp_path)
    out = tmp_path / "out"
    out.mkdir()
    holder = subprocess.Popen(
        [sys.executable, "-c", "import sys, time; from pathlib import Path; "
         "from pcnav.experiment.folder import results_folder_lock\n"
         "with results_folder_lock(Path(sys.argv[1])):\n"
         "    print('held', flush=True); time.sleep(60)", str(out)],
        stdout=subprocess.PIPE)
    try:
        assert holder.stdout.readline() == b"held\n"
        assert run_quiet(config, out, "--workers", "1") == 2
        err = capsys.readouterr().err
        assert f"another pcnav sweep is writing into it (pid {holder.pid} on" in err
        assert len(err.splitlines()) == 1
        assert sorted(p.name for p in out.iterdir()) == [".pcnav.lock", ".pcnav.owner"]
    finally:
        holder.kill()
        holder.wait()
    assert run_quiet(config, out, "--workers", "1", "--trials", "1") == 0  # free again


@pytest.mark.parametrize("command", ["run", "world check"])
def test_a_reader_that_leaves_does_not_stop_the_command(tmp_path, command):
    config = write_tiny_experiment(tmp_path)
    out = tmp_path / "out"
    pcnav_argv = (f"run {config} --out {out} --workers 1 --no-progress --no-figures"
                  if command == "run" else f"world check {tmp_path / 'worlds' / 'tiny.toml'}")
    shell = subprocess.run(
        ["bash", "-c", f"{sys.executable} -m pcnav {pcnav_argv} | head -1 >/dev/null; "
         "echo ${PIPESTATUS[0]} >&2"], capture_output=True, text=True, timeout=300)
    assert shell.stderr.strip().splitlines()[-1] == "0", shell.stderr
    assert "Error" not in shell.stderr, shell.stderr
    if command == "run":
        assert stored_trials(out / "results.sqlite") == 6
        assert (out / "episodes.csv").is_file() and (out / "tiny.md").is_file()


def test_a_folder_turned_read_only_mid_run_stops_cleanly_and_resumes(tmp_path, capsys,
                                                                    monkeypatch):
    config = write_tiny_experiment(tmp_path)
    reference = stored_tiny_run(tmp_path / "reference")
    add_trial = ResultStore.add_trial

    def then_read_only(store, result, cfg):
        add_trial(store, result, cfg)
        store._db.execute("PRAGMA query_only = 1")  # SQLite's "readonly database" from now on

    monkeypatch.setattr(ResultStore, "add_trial", then_read_only)
    out = tmp_path / "out"
    assert run_quiet(config, out, "--workers", "1") == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert f"{out / 'results.sqlite'}: cannot store trial tiny RB=0 trial 1" in err
    assert "readonly" in err
    monkeypatch.setattr(ResultStore, "add_trial", add_trial)
    assert stored_trials(out / "results.sqlite") == 1
    assert run_quiet(config, out, "--workers", "1") == 0
    assert without_seconds(out / "episodes.csv") == without_seconds(reference / "episodes.csv")


def test_a_stored_trial_changed_on_disk_is_refused_naming_it(tmp_path, capsys):
    out = stored_tiny_run(tmp_path)
    database = out / "results.sqlite"
    with sqlite3.connect(database) as db:
        ratios = db.execute("SELECT budget, trial, extra_step_ratio FROM episodes").fetchall()
    data = database.read_bytes()
    # SQLite keeps a REAL as 8 big-endian bytes (a whole number as an integer): overwrite
    # those of a ratio that occurs once.
    budget, trial, ratio = next(r for r in ratios if data.count(struct.pack(">d", r[2])) == 1)
    database.write_bytes(data.replace(struct.pack(">d", ratio), struct.pack(">d", 0.01)))
    with sqlite3.connect(database) as db:  # SQLite's own check sees nothing wrong
        assert db.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    config = tmp_path / "tiny.toml"
    rb = "1e3" if budget else "0"
    expected = f"{database}: trial tiny RB={rb} trial {trial} does not match its checksum"
    for argv in (["run", str(config), "--out", str(out), "--no-progress", "--workers", "1"],
                 ["compare", str(out), str(out), "--budget", str(budget)],
                 ["animate", str(out), "--trial", str(trial), "--budget", str(budget),
                  "--out", str(tmp_path / "a.gif")]):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert expected in err and len(err.splitlines()) == 1, err
    assert not (tmp_path / "a.gif").exists()


def test_a_place_cell_file_edited_between_runs_is_refused(tmp_path, capsys):
    config = write_tiny_experiment(tmp_path)
    cells = tmp_path / "worlds" / "cells.csv"
    cells.write_text("x,y,r\n" + "".join(f"{x / 5},{y / 5},0.16\n" for x in range(-2, 3)
                                         for y in range(-2, 3)))
    world = tmp_path / "worlds" / "tiny.toml"
    world.write_text('place_cells = "cells.csv"\n' + world.read_text())
    out = tmp_path / "out"
    assert run_quiet(config, out, "--workers", "1", "--trials", "1", "--budget", "0") == 0
    cells.write_text(cells.read_text().replace("0.4,0.4,0.16", "0.4,0.4,0.2"))
    assert run_quiet(config, out, "--workers", "1", "--trials", "2", "--budget", "0") == 2
    err = capsys.readouterr().err
    assert "the place cells of world 'tiny' differ" in err, err


def test_temporaries_a_killed_figure_writer_left_are_removed(tmp_path):
    config = write_tiny_experiment(tmp_path)
    out = tmp_path / "out"
    flags = ["--out", str(out), "--workers", "1", "--trials", "1", "--budget", "0",
             "--no-progress"]
    assert main(["run", str(config), *flags]) == 0
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True).stdout.strip()
    stale = [out / "figures" / f".pcnav-tmp-{dead}-tiny_fig5_optimal_paths.png.k2j_3h4g.png",
             out / f".pcnav-tmp-{dead}-table1.md.a1b2c3d4.md"]
    for path in stale:
        path.write_bytes(b"half a file")
    keep = [out / "figures" / ".my notes.png", out / ".tiny_fig5.k2j_3h4g.png",
            out / f".pcnav-tmp-{os.getpid()}-x.md.abcdefgh.md"]  # a live writer's
    for path in keep:
        path.write_text("not pcnav's to delete")
    assert main(["run", str(config), *flags]) == 0
    assert not any(p.exists() for p in stale) and all(p.exists() for p in keep)
    hidden = sorted(p.name for p in out.rglob(".*") if p not in keep)
    assert hidden in ([".pcnav-folder", ".pcnav.lock"], [".pcnav-folder"])


def test_a_sweep_that_would_take_hours_says_so_first(capsys):
    from pcnav.config import Config

    cfg = Config().replace("protocol", budgets=[int(1e15)], trials=1)
    assert warn_if_long(cfg, workers=2) > 3600 * 24 * 365
    err = capsys.readouterr().err
    assert err.startswith("pcnav: warning: 3 trials, up to 3e+15 replay events each: at least")
    assert "years on 2 worker(s)" in err
    assert warn_if_long(Config().replace("protocol", trials=5), workers=2) < 3600
    assert capsys.readouterr().err == ""
