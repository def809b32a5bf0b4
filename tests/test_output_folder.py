"""The output-folder contract: pcnav writes only into a folder it made, an empty one or
one of its own (its marker, or an earlier pcnav's results.sqlite); it never overwrites
or deletes a file it did not write, its temporaries are named ``.pcnav-tmp-…``, and a
refusal leaves nothing behind."""

import os
import sqlite3
import subprocess
import sys

import pytest
from sweep_helpers import TINY_CONFIG, refused, stored_tiny_run, write_tiny_experiment

from pcnav.cli.main import main
from pcnav.errors import PcnavError
from pcnav.experiment.folder import MARKER, check_out_dir
from pcnav.experiment.records import EPISODE_COLUMNS
from pcnav.files import atomic_path, remove_stale_temporaries


def snapshot(folder):
    """Every file under ``folder`` with its bytes (to see that nothing changed)."""
    return {p.relative_to(folder).as_posix(): p.read_bytes()
            for p in sorted(folder.rglob("*")) if p.is_file()}


def run_tiny(config, out, *flags):
    return main(["run", str(config), "--out", str(out), "--workers", "1", "--trials", "1",
                 "--budget", "0", "--no-progress", "--no-figures", *flags])


def dead_pid():
    return int(subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                              capture_output=True, text=True, check=True).stdout)


def test_a_users_folder_is_refused_and_left_as_it_was(tmp_path, capsys):
    config = write_tiny_experiment(tmp_path)
    mine = tmp_path / "mine"
    mine.mkdir()
    for name in ("config.toml", "episodes.csv", "table1.md"):
        (mine / name).write_text(f"the user's own {name}\n")
    before = snapshot(tmp_path)
    refused(capsys, ["run", str(config), "--out", str(mine), "--workers", "1"],
            f"--out {mine}", "did not make", "config.toml")
    assert snapshot(tmp_path) == before


@pytest.mark.parametrize("command", ["budget-curve", "generalization", "export"])
def test_every_writer_into_a_folder_keeps_the_contract(tmp_path, capsys, command):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.md").write_text("the user's\n")
    before = snapshot(tmp_path)
    if command == "export":
        results = stored_tiny_run(tmp_path / "run", "--trials", "1", "--budget", "0")
        before = snapshot(tmp_path)
        argv = ["export", str(results), "--out", str(mine)]
    else:
        argv = [command, str(write_tiny_experiment(tmp_path)), "--out", str(mine),
                "--tables-only"]
        before = snapshot(tmp_path)
    refused(capsys, argv, f"--out {mine}", "notes.md")
    assert snapshot(tmp_path) == before


def test_an_empty_folder_and_an_earlier_pcnavs_folder_stay_usable(tmp_path, capsys):
    config = write_tiny_experiment(tmp_path)
    empty = tmp_path / "empty"
    empty.mkdir()
    assert run_tiny(config, empty) == 0 and (empty / MARKER).is_file()
    # A folder an earlier pcnav made: results.sqlite, no marker, and the user's notes.
    (empty / MARKER).unlink()
    (empty / "notes.md").write_text("the user's\n")
    assert run_tiny(config, empty) == 0  # resumes (and redraws its tables)
    assert main(["run", str(config), "--out", str(empty), "--workers", "1", "--trials", "1",
                 "--budget", "0", "--no-progress"]) == 0  # and its figures
    assert (empty / "notes.md").read_text() == "the user's\n"
    assert (empty / "figures").is_dir()


def test_a_refused_run_into_a_new_folder_leaves_no_folder(tmp_path, capsys):
    config = write_tiny_experiment(tmp_path, TINY_CONFIG.replace("max_actions = 60",
                                                                 "max_actions = 2"))
    before = snapshot(tmp_path)
    refused(capsys, ["run", str(config), "--out", str(tmp_path / "new" / "out")],
            "protocol.max_actions")
    assert snapshot(tmp_path) == before and not (tmp_path / "new").exists()


def test_a_config_named_episodes_cannot_write_over_episodes_csv(tmp_path, capsys):
    write_tiny_experiment(tmp_path)
    config = tmp_path / "episodes.toml"
    config.write_text((tmp_path / "tiny.toml").read_text())
    out = tmp_path / "out"
    assert run_tiny(config, out) == 0
    header = (out / "episodes.csv").read_text().splitlines()[0]
    assert header == ",".join(EPISODE_COLUMNS)
    assert (out / "episodes_table.md").is_file() and (out / "episodes_table.csv").is_file()


def test_the_sweep_of_temporaries_takes_only_its_own_of_ended_processes(tmp_path):
    users = [".old.episodes.csv", ".notes.20261221.md", ".table1.a1b2c3d4.md", "x.png"]
    for name in users:
        (tmp_path / name).write_text("the user's")
    dead = dead_pid()
    stale = tmp_path / f".pcnav-tmp-{dead}-table1.md.a1b2c3d4.md"
    live = tmp_path / f".pcnav-tmp-{os.getppid()}-table1.md.a1b2c3d4.md"
    for path in (stale, live):
        path.write_text("half")
    assert remove_stale_temporaries(tmp_path) == [stale]
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(users + [live.name])


def test_a_write_names_its_target_never_the_temporary(tmp_path, monkeypatch):
    with pytest.raises(PcnavError, match=f"^{tmp_path / 'occupied'}: is a folder"):
        (tmp_path / "occupied").mkdir()
        with atomic_path(tmp_path / "occupied") as tmp:
            tmp.write_text("x")

    def read_only(*args, **kwargs):
        raise PermissionError(13, "Permission denied", str(tmp_path / ".pcnav-tmp-1-a.csv.x"))

    monkeypatch.setattr("pcnav.files.tempfile.mkstemp", read_only)
    with pytest.raises(PcnavError) as err, atomic_path(tmp_path / "a.csv"):
        pass
    assert str(err.value) == f"{tmp_path / 'a.csv'}: cannot write (Permission denied)"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["occupied"]


def test_commands_writing_into_an_occupied_out_name_it(tmp_path, capsys):
    results = stored_tiny_run(tmp_path, "--trials", "1", "--budget", "0")
    occupied = tmp_path / "occupied.gif"
    occupied.mkdir()
    before = snapshot(tmp_path)
    for argv in (["animate", str(results), "--trial", "0", "--out", str(occupied),
                  "--no-progress"],
                 ["compare", str(results), str(results), "--budget", "0",
                  "--out", str(occupied)]):
        err = refused(capsys, argv, str(occupied))
        assert ".pcnav-tmp" not in err
    assert snapshot(tmp_path) == before


def test_a_damaged_export_leaves_no_out_folder(tmp_path, capsys):
    results = stored_tiny_run(tmp_path, "--trials", "1", "--budget", "0")
    with sqlite3.connect(results / "results.sqlite") as db:
        db.execute("UPDATE episodes SET actions = actions + 1 WHERE episode = 2")
    out = tmp_path / "export" / "out"
    refused(capsys, ["export", str(results), "--out", str(out)], "checksum")
    assert not (tmp_path / "export").exists()


def test_a_dropped_table_is_refused_by_name_and_not_recreated(tmp_path, capsys):
    results = stored_tiny_run(tmp_path, "--trials", "1", "--budget", "0")
    database = results / "results.sqlite"
    with sqlite3.connect(database) as db:
        db.execute("DROP TABLE snapshots")
    before = snapshot(tmp_path)
    refused(capsys, ["run", str(tmp_path / "tiny.toml"), "--out", str(results), "--trials",
                     "1", "--budget", "0", "--workers", "1"], str(database), "no table snapshots")
    refused(capsys, ["animate", str(results), "--trial", "0", "--out",
                     str(tmp_path / "a.gif")], "no table snapshots")
    assert snapshot(tmp_path) == before


@pytest.fixture
def read_only(monkeypatch):
    """Every temporary pcnav makes fails as in a read-only folder (root writes anywhere)."""

    def refuse(suffix=None, prefix=None, dir=None, *args, **kwargs):
        raise PermissionError(13, "Permission denied", f"{dir}/{prefix}a1b2c3d4{suffix or ''}")

    monkeypatch.setattr("tempfile.mkstemp", refuse)
    monkeypatch.setattr("tempfile.mkdtemp", refuse)


WRITERS = {
    "world generate": ["world", "generate", "--walls", "0", "--seed", "1", "--out", "{d}/w.toml"],
    "world plot": ["world", "plot", "M104", "--out", "{d}/w.png"],
    "world suite": ["world", "suite", "--seed", "1", "--out", "{d}/suite"],
    "animate": ["animate", "{r}", "--trial", "0", "--out", "{d}/a.gif", "--no-progress"],
    "plot": ["plot", "trajectory", "{r}", "--trial", "0", "--out", "{d}/t.png"],
    "compare": ["compare", "{r}", "{r}", "--budget", "0", "--out", "{d}/c.md"],
    "export": ["export", "{r}", "--out", "{d}/export"],
}


@pytest.fixture(scope="module")
def stored(tmp_path_factory):
    """A results folder of one tiny trial at RB = 0."""
    return stored_tiny_run(tmp_path_factory.mktemp("stored"), "--trials", "1", "--budget", "0")


@pytest.mark.parametrize("command", WRITERS)
def test_a_read_only_out_is_named_never_the_temporary(tmp_path, capsys, stored, read_only,
                                                      command):
    d = tmp_path / "ro"
    d.mkdir()
    refused(capsys, [a.format(d=d, r=stored) for a in WRITERS[command]], str(d),
            "Permission denied")
    assert ".pcnav-tmp" not in capsys.readouterr().err
    assert list(d.iterdir()) == []


def test_a_run_in_a_subfolder_makes_a_study_folder_not_a_run_folder(tmp_path, capsys):
    """A user's folder that holds a run among its own files is no run folder to write
    config.toml into; as a study's folder (its variants one level down) it stays usable."""
    config = write_tiny_experiment(tmp_path)
    study = tmp_path / "study"
    assert run_tiny(config, study / "paper") == 0
    assert not (study / MARKER).exists()  # (made on the way, not written into)
    (study / "config.toml").write_text("the user's\n")
    before = snapshot(tmp_path)
    refused(capsys, ["run", str(config), "--out", str(study)], "did not make", "config.toml")
    assert snapshot(tmp_path) == before
    check_out_dir(study, study=True)  # budget-curve, generalization and compare-rl's OUT
