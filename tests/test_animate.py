"""``pcnav animate``: a GIF of a stored trial, frame counts, the greedy field, bad input."""

import subprocess
import sys

import numpy as np
import pytest
from PIL import Image
from sweep_helpers import stored_tiny_run

from pcnav.cli.main import main
from pcnav.experiment.results import open_stored_trial
from pcnav.experiment.store import ResultStore
from pcnav.report.animation import TopView, TrialAnimation, frame_indices, headings_along


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    """A real ``pcnav run`` of the tiny experiment: one trial at RB = 0 and at RB = 1000."""
    return stored_tiny_run(tmp_path_factory.mktemp("animate"), "--trials", "1")


def stored_actions(results, budget: int) -> list[int]:
    with ResultStore(results / "results.sqlite") as store:
        return [ep.actions for ep in store.load_trial("tiny", budget, 0).episodes]


def test_the_gif_has_one_frame_per_shown_position_of_each_episode(results, tmp_path, capsys):
    gif = tmp_path / "trial.gif"
    assert main(["animate", str(results), "--trial", "0", "--budget", "1e3", "--out", str(gif),
                 "--frames-per-episode", "6", "--fps", "5"]) == 0
    actions = stored_actions(results, 1000)
    expected = sum(min(a + 1, 6) for a in actions)
    captured = capsys.readouterr()
    assert captured.out.strip() == f"animation: {gif} ({expected} frames, {expected / 5:.1f} s)"
    assert captured.err.count("100%") == 1 and f"{expected}/{expected}" in captured.err
    with Image.open(gif) as image:
        assert image.format == "GIF" and image.n_frames == expected
        assert image.info["duration"] == 200
        image.seek(expected - 1)
        assert image.size[0] > 200 and image.size[1] > 200
    assert sorted(p.name for p in tmp_path.iterdir()) == ["trial.gif"]  # no temp file left


def test_frame_indices_show_every_position_or_an_even_subsample():
    np.testing.assert_array_equal(frame_indices(4, 100), [0, 1, 2, 3, 4])
    np.testing.assert_array_equal(frame_indices(0, 100), [0])
    np.testing.assert_array_equal(frame_indices(10, 4), [0, 3, 6, 10])
    shown = frame_indices(3999, 100)
    assert len(shown) == 100 and shown[0] == 0 and shown[-1] == 3999
    assert (np.diff(shown) >= 1).all()
    np.testing.assert_array_equal(frame_indices(5, 6), np.arange(6))


def test_headings_follow_the_moves():
    xy = np.array([[0.0, 0.0], [0.08, 0.0], [0.08, 0.08], [0.0, 0.0]])
    np.testing.assert_allclose(headings_along(xy), [0.0, 0.0, np.pi / 2, -3 * np.pi / 4])


def test_the_greedy_field_has_one_arrow_per_learned_cell_along_its_action(results):
    data = TrialAnimation.of(open_stored_trial(results, 0, budget=1000))
    snapshot = data.trial.snapshot
    learned = snapshot["value_per_episode"][2] != 0
    assert 0 < learned.sum() < len(learned)  # the goal was reached: some cells learned
    view = TopView(data.world, data.robot_radius, data.cells)
    view.show_field(snapshot["greedy_per_episode"][2], learned)
    arrows = view._field
    np.testing.assert_allclose(arrows.get_offsets(), data.cells[learned])
    theta = snapshot["greedy_per_episode"][2][learned] * np.pi / 4
    np.testing.assert_allclose(np.arctan2(arrows.V, arrows.U), np.arctan2(np.sin(theta),
                                                                          np.cos(theta)))
    view.show_field(None)
    assert view._field is None and view.rgb().shape[2] == 3


@pytest.mark.parametrize("args, message", [
    (["{missing}", "--trial", "0"], "no such results folder"),
    (["{empty}", "--trial", "0"], "no results.sqlite"),
    (["{results}", "--trial", "0"], "the results hold 2 budgets (0, 1000): choose one "
                                    "with --budget"),
    (["{results}", "--trial", "3", "--budget", "0"], "--trial 3: no such trial of tiny RB=0 "
                                                     "(stored: 0-0)"),
    (["{results}", "--trial", "0", "--budget", "5"], "--budget 5: no such budget"),
    (["{results}", "--trial", "0", "--budget", "0", "--world", "M204"],
     "--world M204: no such world in the results (stored: tiny)"),
    (["{results}", "--trial", "zero", "--budget", "0"], "--trial 'zero': not an integer"),
    (["{results}", "--trial", "0", "--budget", "0", "--fps", "0"],
     "--fps 0: must be in 0.01..100"),
    (["{results}", "--trial", "0", "--budget", "0", "--fps", "1e12"], "--fps 1e+12: must be in"),
    (["{results}", "--trial", "0", "--budget", "0", "--fps", "101"], "--fps 101: must be in"),
    (["{results}", "--trial", "0", "--budget", "0", "--fps", "nan"], "--fps nan: must be in"),
    (["{results}", "--trial", "0", "--budget", "0", "--frames-per-episode", "1"],
     "--frames-per-episode 1: must be >= 2"),
])
def test_bad_input_is_one_line_exit_2_and_writes_nothing(results, tmp_path, capsys, args,
                                                         message):
    (tmp_path / "empty").mkdir()
    paths = {"missing": tmp_path / "nowhere", "empty": tmp_path / "empty", "results": results}
    gif = tmp_path / "out.gif"
    argv = ["animate", *(a.format(**paths) for a in args), "--out", str(gif)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("pcnav: error: ") and message in err and err.count("\n") == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["empty"]


@pytest.mark.parametrize("out, message", [("trial.png", "must be a .gif file"),
                                          ("no/such/folder/trial.gif", "no such folder")])
def test_a_bad_out_path_is_refused_before_anything_is_drawn(results, tmp_path, capsys, out,
                                                            message):
    assert main(["animate", str(results), "--trial", "0", "--budget", "0",
                 "--out", str(tmp_path / out)]) == 2
    assert message in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_a_gif_a_killed_animate_left_half_written_goes_with_the_next_write(results, tmp_path):
    ended = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                           capture_output=True, text=True, check=True).stdout.strip()
    stale = tmp_path / f".pcnav-tmp-{ended}-trial.gif.k2j_3h4g.gif"
    stale.write_bytes(b"GIF89a half")  # what SIGKILL inside animate leaves
    assert main(["animate", str(results), "--trial", "0", "--budget", "0", "--out",
                 str(tmp_path / "trial.gif"), "--frames-per-episode", "2",
                 "--no-progress"]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["trial.gif"]
