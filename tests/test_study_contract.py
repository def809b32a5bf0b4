"""The study contract (pcnav.studies.contract): every study command on one adapter, its
sweeps on the shared backend (a Dask cluster too), a figure per world or drawn whole."""

import pytest
from sweep_helpers import without_seconds, write_tiny_experiment

from pcnav.cli.main import main
from pcnav.studies.contract import Study
from pcnav.studies.generalization import GENERALIZATION, plot_generalization


def _generalization(config, out, *flags):
    return main(["generalization", str(config), "--out", str(out), "--no-progress",
                 "--trials", "1", "--rule", "paper", "--rule", "familiarity", *flags])


def test_a_study_command_runs_its_sweeps_on_the_dask_cluster_given(tmp_path, capsys):
    from distributed import LocalCluster

    config = write_tiny_experiment(tmp_path)
    assert _generalization(config, tmp_path / "local", "--workers", "1") == 0
    capsys.readouterr()
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:
        assert _generalization(config, tmp_path / "dask", "--scheduler",
                               cluster.scheduler_address) == 0
        address = cluster.scheduler_address
    out = capsys.readouterr().out
    # Each rule's sweep ran there (RB = 0 under the first rule only).
    assert out.count(f"trials to run on Dask scheduler {address}") == 2
    assert "2 of 2 trials" in out and "1 of 1 trials" in out
    for rule in ("paper", "familiarity"):
        assert without_seconds(tmp_path / "dask" / rule / "episodes.csv") == \
            without_seconds(tmp_path / "local" / rule / "episodes.csv")
    assert (tmp_path / "dask" / "generalization.csv").read_text() == \
        (tmp_path / "local" / "generalization.csv").read_text()


def test_a_study_draws_one_panel_per_world_or_its_whole_figure():
    parts = ("x", "sweeps", ("a",), list, lambda cfg, v: cfg, list, lambda rows, f: "")
    with pytest.raises(TypeError, match="give plot .* or figure"):
        Study(*parts)
    with pytest.raises(TypeError, match="not both"):
        Study(*parts, plot=lambda *a, **k: None, figure=lambda rows, folder: None)
    # generalization draws its figure whole: the median and the capped share per class.
    rows = [{"rule": "paper", "budget": 1000, "clutter": "all", "median": 1.0, "q1": 0.5,
             "q3": 2.0, "capped_share": 0.0}]
    assert GENERALIZATION.plot is None
    fig = GENERALIZATION.figure(rows, None)
    assert len(fig.axes) == 2
    assert [a.get_ylabel() for a in fig.axes] == [
        a.get_ylabel() for a in plot_generalization(rows)[1]]
