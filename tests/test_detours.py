"""The path-matrix property of the paper's Fig. 4 (docs/model.md section 7)."""

from pathlib import Path

import numpy as np
import pytest

from pcnav.config import load_config
from pcnav.core.place_cells import PlaceCells
from pcnav.sim.world import load_world
from pcnav.studies.detours import (
    measure_path,
    plot_detour,
    run_detours,
    run_detours_experiment,
    scripted_paths,
    walk,
)

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def open_world():
    return load_world(REPO / "worlds/M000.toml")


def test_walk_steps_are_one_step_long():
    positions = walk(np.array([[0.0, 0.0], [0.2, 0.0], [0.2, 0.3]]), 0.08)
    steps = np.linalg.norm(np.diff(positions, axis=0), axis=1)
    assert np.allclose(positions[[0, -1]], [[0, 0], [0.2, 0.3]])
    assert steps.max() <= 0.08 + 1e-12 and np.isclose(steps.sum(), 0.5, atol=0.03)


def test_detours_begin_and_end_on_the_route(open_world):
    cfg = load_config(REPO / "experiments/detours.toml")
    for waypoints, detour in scripted_paths(open_world, cfg).values():
        # the path passes the detour point at least twice: it leaves and comes back
        assert (np.linalg.norm(waypoints - detour, axis=1) < 1e-9).sum() >= 2
        assert np.allclose(waypoints[0], open_world.starts[0])
        assert np.allclose(waypoints[-1], open_world.goal)


@pytest.mark.parametrize("start, detour_at", [(1, 0.4), (1, 0.3), (3, 0.5), (4, 0.3)])
def test_strongest_connection_at_the_detour_follows_the_route(open_world, start, detour_at):
    cfg = load_config(REPO / "experiments/detours.toml",
                      [f"detours.start={start}", f"detours.detour_at={detour_at}"])
    for result in run_detours(cfg, open_world):
        assert result.holds, (result.name, result.error_deg)
        assert result.error_deg <= 45.0


def test_without_the_return_the_detour_wins(open_world):
    """Control: a path that turns off at the detour point and never comes back leaves
    the detour cell's strongest connection pointing into the detour, not the route."""
    cfg = load_config(REPO / "experiments/detours.toml", ["detours.deviation=0.6"])
    waypoints, detour = scripted_paths(open_world, cfg)["deviation"]
    one_way = waypoints[:3]  # start -> detour point -> out to the side, no return
    cells = PlaceCells.from_config(cfg.place_cells, open_world.arena)
    result = measure_path("one-way", one_way, detour, cells, open_world, cfg)
    assert not result.holds and result.error_deg > 45.0


def test_experiment_writes_table_and_figure(tmp_path):
    cfg = load_config(REPO / "experiments/detours.toml")
    results = run_detours_experiment(cfg, tmp_path)
    assert [r.name for r in results] == ["loop", "deviation"]
    assert (tmp_path / "figures/detours.png").read_bytes()[:4] == b"\x89PNG"
    table = (tmp_path / "detours.md").read_text()
    assert table.count("| yes |") == 2


def test_pcnav_run_dispatches_the_detours_experiment(tmp_path, capsys):
    from pcnav.cli.main import main

    assert main(["run", str(REPO / "experiments/detours.toml"), "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "loop:" in out and "deviation:" in out and "(holds)" in out
    assert (tmp_path / "detours.md").exists()
    assert main(["run", str(REPO / "experiments/detours.toml"), "--out", str(tmp_path / "x"),
                 "--set", "detours.start=9"]) == 2
    assert "detours.start: M000 has starts 1-4" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_the_figure_draws_the_walked_path_and_each_cell_strongest_connection(open_world):
    cfg = load_config(REPO / "experiments/detours.toml")
    cells = PlaceCells.for_world(cfg.place_cells, open_world)
    result = run_detours(cfg, open_world, cells)[0]
    fig, ax = plot_detour(result, cells, open_world)
    (walked,) = [line for line in ax.get_lines() if line.get_label() == "walked path"]
    np.testing.assert_array_equal(walked.get_xydata(), result.positions)
    (arrows,) = ax.collections
    has = result.strongest >= 0
    np.testing.assert_allclose(arrows.get_offsets(), cells.centres[has])
    np.testing.assert_allclose(np.stack([arrows.U, arrows.V], axis=1),
                               cells.centres[result.strongest[has]] - cells.centres[has])
    (circle,) = [line for line in ax.get_lines() if line.get_label() == "detour cell"]
    np.testing.assert_array_equal(circle.get_xydata()[0], cells.centres[result.cell])
    assert "holds" in ax.get_title()
