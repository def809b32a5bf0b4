"""pcnav stuck: a stored capped episode rerun and drawn; anything else refused."""

import numpy as np
import pytest
from sweep_helpers import stored_tiny_run

from pcnav.cli.main import main
from pcnav.experiment.store import ResultStore
from pcnav.studies.stuck import load_stuck_case, oscillation, stuck_figure


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    out = stored_tiny_run(tmp_path_factory.mktemp("stuck"), "--trials", "2", "--budget", "1000")
    with ResultStore(out / "results.sqlite") as store:
        rows = store.episode_rows()
    capped = [r for r in rows if r["capped"]]
    reached = [r for r in rows if not r["capped"]]
    assert capped and reached  # max_actions = 60 on the tiny world: some of each
    return out, capped[0], reached[0]


def _argv(out, row, png):
    return ["stuck", str(out), "--world", "tiny", "--budget", str(row["budget"]),
            "--trial", str(row["trial"]), "--episode", str(row["episode"]), "--out", str(png)]


def test_a_capped_episode_is_rerun_exactly_and_drawn(results, tmp_path, capsys):
    out, capped, _ = results
    case = load_stuck_case(out, "tiny", capped["budget"], capped["trial"], capped["episode"])
    # The rerun is checked against every stored episode up to this one; its own actions too.
    assert case.start.record["actions"] == capped["actions"] == 60
    assert case.start.record["capped"]
    points, counts = oscillation(case.start.record["true_xy"])
    assert counts.sum() == 61 and (counts[:-1] >= counts[1:]).all()
    fig, ax = stuck_figure(case)
    (trajectory,) = [line for line in ax.get_lines() if line.get_label().startswith("episode")]
    np.testing.assert_array_equal(trajectory.get_xydata(), case.start.record["true_xy"])
    (circled,) = [c for c in ax.collections if c.get_label().startswith("most visited")]
    np.testing.assert_array_equal(circled.get_offsets(), points[:3])
    x0, x1 = ax.get_xlim()
    assert (x0 + x1) / 2 == pytest.approx(points[0][0]) and "capped" in ax.get_title()
    png = tmp_path / "stuck.png"
    assert main(_argv(out, capped, png)) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "60 actions" in capsys.readouterr().out


@pytest.mark.parametrize("change, message", [
    ({}, "reached the goal"),
    ({"trial": 7}, "--trial 7: no such trial of tiny RB=1e3 (stored: 0-1)"),
    ({"episode": 5}, "has episodes 1-4"),
])
def test_anything_but_a_stored_capped_episode_is_one_line_exit_2(results, tmp_path, capsys,
                                                                 change, message):
    out, _, reached = results
    png = tmp_path / "stuck.png"
    assert main(_argv(out, {**reached, **change}, png)) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err and err.startswith("pcnav: error:")
    assert not png.exists()
