"""Results from outside the sweep: the run folder's config.toml, pcnav.open_results,
``pcnav export`` (trajectories.csv) and ``pcnav plot trajectory``."""

import csv
import sqlite3

import numpy as np
import pytest
from sweep_helpers import stored_tiny_run, write_tiny_experiment

import pcnav
from pcnav.cli.main import main
from pcnav.config import load_config
from pcnav.experiment.records import EPISODE_COLUMNS, to_toml
from pcnav.experiment.results import TRAJECTORY_COLUMNS, ResultsError
from pcnav.experiment.store import ResultsMismatchError, ResultStore
from pcnav.experiment.trial import Session


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    """One stored tiny run: 2 trials per budget (0 and 1e3), 16 episodes."""
    return stored_tiny_run(tmp_path_factory.mktemp("run"), "--trials", "2")


def test_the_run_folder_holds_the_resolved_config_before_the_first_trial(tmp_path,
                                                                          monkeypatch):
    config = write_tiny_experiment(tmp_path)
    out = tmp_path / "out"
    seen = []
    run_trial = Session.run_trial

    def checking(self, *args):
        seen.append((out / "config.toml").is_file())
        return run_trial(self, *args)

    monkeypatch.setattr(Session, "run_trial", checking)
    flags = ["--trials", "1", "--budget", "0", "--seed", "7"]
    assert main(["run", str(config), "--out", str(out), "--workers", "1", "--no-figures",
                 "--no-progress", *flags]) == 0
    assert seen == [True]
    expected = load_config(config, ["protocol.trials=1", ("protocol", "budgets", [0]),
                                    "protocol.seed=7"])
    written = (out / "config.toml").read_text()
    assert written == to_toml(expected)  # what `pcnav config` prints for the same run
    assert load_config(out / "config.toml") == expected  # a config that reruns the sweep


def test_open_results_gives_episode_records_and_trajectory_arrays(results):
    with pcnav.open_results(results) as opened:
        episodes = opened.episodes()
        assert len(episodes) == 16 and list(episodes[0]) == list(EPISODE_COLUMNS)
        assert opened.trials() == [("tiny", b, t) for b in (0, 1000) for t in (0, 1)]
        row = next(e for e in episodes if (e["budget"], e["trial"], e["episode"]) == (1000, 1, 3))
        ep = opened.trajectory("tiny", 1000, 1, 3)
        assert ep.true_xy.shape == ep.odometry_xy.shape == (row["actions"] + 1, 2)
        assert (ep.actions, ep.start) == (row["actions"], row["start"])
        with ResultStore.read(results / "results.sqlite") as store:
            stored = store.load_trial("tiny", 1000, 1).episodes[2]
        np.testing.assert_array_equal(ep.true_xy, stored.true_xy)
        assert opened.config("tiny", 0, 0).protocol.max_actions == 60
        with pytest.raises(ResultsError, match="no episode 5 of tiny RB=1e3 trial 1"):
            opened.trajectory("tiny", 1000, 1, 5)


def test_open_results_refuses_what_is_not_a_results_folder_and_writes_nothing(tmp_path):
    with pytest.raises(ResultsError, match="no such results folder"):
        pcnav.open_results(tmp_path / "typo")
    with pytest.raises(ResultsError, match="not a results folder"):
        pcnav.open_results(tmp_path)
    assert list(tmp_path.iterdir()) == []  # no results.sqlite made on the way
    (tmp_path / "results.sqlite").write_text("not a database")
    with pytest.raises(ResultsError, match="not a results database"):
        pcnav.open_results(tmp_path)
    other = tmp_path / "other"
    other.mkdir()
    sqlite3.connect(other / "results.sqlite").close()  # an SQLite file, but no sweep in it
    with pytest.raises(ResultsError, match="not a results database"):
        pcnav.open_results(other)


def test_a_store_opened_for_reading_is_never_created(tmp_path):
    with pytest.raises(ResultsMismatchError, match="no such results database"):
        ResultStore.read(tmp_path / "typo.sqlite")
    assert not (tmp_path / "typo.sqlite").exists()


def test_export_writes_one_row_per_position_equal_to_the_stored_trajectories(results,
                                                                              tmp_path, capsys):
    out = tmp_path / "export"
    assert main(["export", str(results), "--out", str(out)]) == 0
    assert "(16 episodes)" in capsys.readouterr().out
    with (out / "trajectories.csv").open(newline="") as handle:
        reader = csv.reader(handle)
        assert tuple(next(reader)) == TRAJECTORY_COLUMNS
        rows = list(reader)
    with pcnav.open_results(results) as opened:
        episodes = list(opened.trajectories())
    assert len(rows) == sum(ep.actions + 1 for ep in episodes)
    at = 0
    for ep in episodes:
        mine = rows[at:at + ep.actions + 1]
        at += ep.actions + 1
        assert {tuple(r[:4]) for r in mine} == {(ep.world, str(ep.budget), str(ep.trial),
                                                 str(ep.episode))}
        assert [int(r[4]) for r in mine] == list(range(ep.actions + 1))
        values = np.array([[float(v) for v in r[5:]] for r in mine])
        np.testing.assert_array_equal(values[:, :2], ep.true_xy)  # repr: exact round trip
        np.testing.assert_array_equal(values[:, 2:], ep.odometry_xy)


def test_export_refuses_a_folder_without_results_and_writes_nothing(tmp_path, capsys):
    assert main(["export", str(tmp_path / "typo"), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"pcnav: error: {tmp_path / 'typo'}: no such results folder"
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("name, magic", [("t.png", b"\x89PNG"), ("t.svg", b"<?xml"),
                                         ("t.pdf", b"%PDF")])
def test_plot_trajectory_writes_the_format_of_its_extension(results, tmp_path, capsys, name,
                                                            magic):
    out = tmp_path / name
    assert main(["plot", "trajectory", str(results), "--budget", "1e3", "--trial", "1",
                 "--episode", "2", "--episode", "4", "--out", str(out)]) == 0
    assert out.read_bytes().startswith(magic)
    assert capsys.readouterr().out.strip() == \
        f"trajectory: {out} (tiny RB=1e3 trial 1, episodes 2, 4)"


def test_plot_trajectory_format_dpi_and_a_legend_inside_one_panel(results, tmp_path, capsys):
    from PIL import Image

    base = ["plot", "trajectory", str(results), "--budget", "1e3", "--trial", "1"]
    assert main([*base, "--episode", "3", "--format", "pdf", "--out", str(tmp_path / "a")]) == 0
    assert (tmp_path / "a.pdf").read_bytes().startswith(b"%PDF")
    assert capsys.readouterr().out.strip() == \
        f"trajectory: {tmp_path / 'a.pdf'} (tiny RB=1e3 trial 1, episode 3)"
    sizes = []
    for dpi in ("60", "120"):
        out = tmp_path / f"d{dpi}.png"
        assert main([*base, "--episode", "3", "--dpi", dpi, "--out", str(out)]) == 0
        sizes.append(Image.open(out).size)
    assert sizes[1][0] == pytest.approx(2 * sizes[0][0], abs=2)
    # One panel: the legend wraps into the figure's width instead of running off both edges.
    from pcnav.experiment.results import open_stored_trial
    from pcnav.report.trajectories import plot_episode_grid

    stored = open_stored_trial(results, 1, budget=1000)
    try:
        fig = plot_episode_grid(stored.world, [stored.result.episodes[:1]],
                                stored.session.optimal_paths(stored.world_path))
    finally:
        stored.session.close()
    fig.canvas.draw()
    box = fig.legends[0].get_window_extent()
    assert box.x0 >= 0 and box.x1 <= fig.bbox.width
    assert main([*base, "--format", "svg", "--out", str(tmp_path / "b.png")]) == 2
    assert "a .png file, but --format svg" in capsys.readouterr().err
    assert main([*base, "--dpi", "5", "--out", str(tmp_path / "c.png")]) == 2
    assert not list(tmp_path.glob("[bc].*"))


@pytest.mark.parametrize("flags, message", [
    (["--trial", "1", "--out", "t.gif"], "--out t.gif: must end in .png, .svg, .pdf"),
    (["--trial", "1", "--out", "t.png"], "the results hold 2 budgets (0, 1000): choose one "
                                         "with --budget"),
    (["--trial", "1", "--budget", "0", "--episode", "5", "--out", "t.png"],
     "--episode 5: the trial has episodes 1-4"),
])
def test_plot_trajectory_bad_input_is_one_line_and_writes_nothing(results, tmp_path, capsys,
                                                                  monkeypatch, flags, message):
    monkeypatch.chdir(tmp_path)
    assert main(["plot", "trajectory", str(results), *flags]) == 2
    assert capsys.readouterr().err.strip() == f"pcnav: error: {message}"
    assert list(tmp_path.iterdir()) == []


def test_plot_run_redraws_a_runs_figures_in_any_format(results, tmp_path, capsys):
    out = tmp_path / "pdf"
    assert main(["plot", "run", str(results), "--format", "pdf", "--dpi", "72",
                 "--out", str(out)]) == 0
    pdfs = sorted(out.glob("*.pdf"))
    assert [p.name for p in pdfs] == [f"tiny_{name}.pdf" for name in (
        "fig5_optimal_paths", "fig6_extra_step_ratio", "fig7_trajectories",
        "path_matrix_value")]
    assert all(p.read_bytes().startswith(b"%PDF") for p in pdfs)
    assert capsys.readouterr().out.strip() == f"figures: {out} (4 PDF)"
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("a user's file")
    assert main(["plot", "run", str(results), "--out", str(mine)]) == 2
    assert main(["plot", "run", str(tmp_path / "typo")]) == 2
    assert main(["plot", "run", str(results), "--dpi", "3", "--out", str(tmp_path / "x")]) == 2
    assert sorted(p.name for p in mine.iterdir()) == ["notes.txt"]
    assert not (tmp_path / "x").exists()
