"""Episodes and replay sized to the world (issue 25, item 3): protocol.cap_per_optimum and
protocol.budget_scale, hand-computed on small worlds; the paper's protocol untouched."""

import csv

import pytest
from sweep_helpers import TINY_CONFIG, refused, write_tiny_experiment

from pcnav.cli.main import build_parser, main
from pcnav.cli.run import flag_overrides
from pcnav.config import ProtocolConfig, episode_cap, load_config, world_budget
from pcnav.experiment.sweep import plan
from pcnav.experiment.trial import Session

# Open arenas: the goal 0.6 m east of start 1 and 0.2 m east of start 2, reached within
# 0.1 m in steps of 0.08 m: ceil(0.5 / 0.08) = 7 and ceil(0.1 / 0.08) = 2 moves east.
LINE = """\
name = "{name}"
arena = {arena}
goal = [0.3, 0.0]
goal_radius = 0.1
wall_thickness = 0.01
starts = [[-0.3, 0.0], [0.1, 0.0]]
walls = []
"""
ONE_M = "[-0.5, 0.5, -0.5, 0.5]"  # 1 m x 1 m: 10 x 10 cells at the paper's spacing
PAPER = "[-1.1, 1.1, -1.5, 1.5]"  # 2.2 m x 3.0 m: the paper's 20 x 28 = 560 cells
FOUR_X = "[-2.2, 2.2, -3.0, 3.0]"  # 4.4 m x 6.0 m: 39 x 55 = 2,145 cells


def session(tmp_path, *overrides, arenas=(("line", ONE_M),)):
    paths = []
    for name, arena in arenas:
        (path := tmp_path / f"{name}.toml").write_text(LINE.format(name=name, arena=arena))
        paths.append(str(path))
    return Session(load_config(None, [("protocol", "worlds", paths), *overrides]))


def test_the_cap_and_budget_by_hand():
    fixed = ProtocolConfig()
    assert episode_cap(fixed, 75) == 4000 and world_budget(fixed, 16_000_000, 2145) == 16e6
    follows = ProtocolConfig(cap_per_optimum=75, budget_scale="place_cells")
    assert [episode_cap(follows, m) for m in (13, 53, 54, 75)] == [4000, 4000, 4050, 5625]
    assert episode_cap(ProtocolConfig(cap_per_optimum=1.1, max_actions=1), 10) == 11
    # 16e6 x 2145 / 560 = 61,285,714.29; x 100 / 560 = 2,857,142.86; halves round up.
    assert world_budget(follows, 16_000_000, 2145) == 61_285_714
    assert world_budget(follows, 16_000_000, 100) == 2_857_143
    assert world_budget(follows, 14, 20) == 1 and world_budget(follows, 13, 20) == 0


def test_caps_follow_each_starts_optimum(tmp_path):
    s = session(tmp_path, ("protocol", "max_actions", 50), ("protocol", "cap_per_optimum", 10))
    path = s.cfg.protocol.worlds[0]
    assert s.optimal_actions(path) == [7, 2]
    assert s.caps(path) == [70, 50]  # max(50, 10 x 7), max(50, 10 x 2)
    fixed = session(tmp_path, ("protocol", "max_actions", 50))
    assert fixed.caps(path) == [50, 50]


def test_an_episode_stops_at_its_starts_cap(tmp_path):
    s = session(tmp_path, ("protocol", "max_actions", 1), ("protocol", "cap_per_optimum", 1.5))
    path = s.cfg.protocol.worlds[0]
    assert s.caps(path) == [11, 3]  # ceil(1.5 x 7), ceil(1.5 x 2)
    caps = s.caps(path)
    episodes = [e for trial in range(6) for e in s.run_trial(path, 0, trial).episodes]
    s.close()
    for e in episodes:
        assert e.actions == caps[e.start - 1] if e.capped else e.actions < caps[e.start - 1]
    assert {e.start for e in episodes if e.capped} == {1, 2}  # both caps were met


def test_budgets_scale_with_the_place_cells_of_a_4x_area_arena(tmp_path):
    s = session(tmp_path, ("protocol", "budget_scale", "place_cells"),
                arenas=(("paper", PAPER), ("big", FOUR_X)))
    paper, big = s.cfg.protocol.worlds
    assert (len(s.cells(paper)), len(s.cells(big))) == (560, 2145)
    assert s.budgets(paper) == [0, 16_000_000] and s.budgets(big) == [0, 61_285_714]
    assert [(t.world, t.budget) for t in plan(s.cfg, s) if t.trial == 0] == \
        [("paper", 0), ("paper", 16_000_000), ("big", 0), ("big", 61_285_714)]
    fixed = session(tmp_path, arenas=(("big", FOUR_X),))
    assert fixed.budgets(fixed.cfg.protocol.worlds[0]) == [0, 16_000_000]


@pytest.mark.parametrize("name", ["table1", "table1_dynamic", "table1_remedy"])
def test_the_papers_protocol_keeps_its_fixed_cap_and_budgets(name):
    protocol = load_config(name).protocol
    assert (protocol.cap_per_optimum, protocol.budget_scale) == (0, "fixed")
    assert protocol.max_actions == 4000 and protocol.budgets == [0, 16_000_000]


@pytest.mark.parametrize("name", ["navigate", "navigate_dynamic"])
def test_navigate_follows_the_world_yet_keeps_the_papers_worlds_as_they_were(name):
    cfg = load_config(name)
    assert (cfg.protocol.cap_per_optimum, cfg.protocol.budget_scale) == (75, "place_cells")
    s = Session(cfg)
    for path in cfg.protocol.worlds:  # M000, M104, M204: optima of 13-40 actions
        assert s.caps(path) == [4000] * 4 and s.budgets(path) == [0, 16_000_000]


def test_an_explicit_budget_wins(tmp_path):
    config = write_tiny_experiment(tmp_path, TINY_CONFIG.replace(
        "max_actions = 60", 'max_actions = 60\nbudget_scale = "place_cells"'))
    args = build_parser().parse_args(["run", str(config), "--budget", "5600"])
    cfg = load_config(config, flag_overrides(args))
    assert cfg.protocol.budgets == [5600] and cfg.protocol.budget_scale == "fixed"


def test_a_run_stores_and_reports_each_worlds_cap_and_budget(tmp_path, capsys):
    # tiny: 10 x 10 = 100 cells, so a listed 5600 is 5600 x 100 / 560 = 1000 events.
    config = write_tiny_experiment(tmp_path, TINY_CONFIG.replace(
        "budgets = [0, 1000]\ntrials = 3\nmax_actions = 60",
        'budgets = [0, 5600]\ntrials = 1\nmax_actions = 60\ncap_per_optimum = 2\n'
        'budget_scale = "place_cells"'))
    out = tmp_path / "out"
    assert main(["run", str(config), "--out", str(out), "--workers", "1", "--no-figures",
                 "--no-progress"]) == 0
    printed = capsys.readouterr().out
    assert "tiny RB=1e3: 1 trials" in printed and "(RB 5600 x 100/560 place cells)" in printed
    with (out / "episodes.csv").open() as handle:
        assert {r["budget"] for r in csv.DictReader(handle)} == {"0", "1000"}
    table = (out / "tiny.md").read_text()
    assert "RB=1e3 median" in table and "listed: 0, 5600" in table
    assert "the cap of max(60, 2 x the start's optimum) actions" in table
    # Rerun with --budget: the listed budget as given, a budget the folder does not hold.
    assert main(["run", str(config), "--out", str(out), "--workers", "1", "--no-figures",
                 "--no-progress", "--budget", "1000"]) == 2
    assert "protocol.budget_scale" in capsys.readouterr().err  # another config: refused


@pytest.mark.parametrize("flags, expected", [
    (["--set", "protocol.budget_scale='cells'"],
     "protocol.budget_scale: must be one of 'fixed', 'place_cells', not 'cells'"),
    (["--set", "protocol.cap_per_optimum=0.5"],
     "protocol.cap_per_optimum: must be 0 (every episode capped at protocol.max_actions) "
     "or at least 1"),
    (["--set", "protocol.cap_per_optimum=-1"], "protocol.cap_per_optimum: must be >= 0.0"),
    (["--set", "protocol.budget_scale='place_cells'", "--set", "protocol.budgets=[1, 2]"],
     "protocol.budgets, protocol.budget_scale: 1 and 2 make the same number of events on "
     "tiny's 100 place cells"),
    (["--set", "protocol.budget_scale='place_cells'", "--set", "protocol.budgets=[9e18]",
      "--set", "place_cells.columns=30", "--set", "place_cells.rows=30"],
     "protocol.budgets, protocol.budget_scale: 9e18 makes 1.44643e+19 events on tiny's 900 "
     "place cells (protocol.budget_scale = 'place_cells': x 900/560), more than 64 bits"),
])
def test_bad_values_are_refused_naming_file_and_key(tmp_path, capsys, flags, expected):
    config = write_tiny_experiment(tmp_path)
    err = refused(capsys, ["run", str(config), "--out", str(tmp_path / "out"), *flags],
                  expected)
    assert str(config) in err
    assert not (tmp_path / "out").exists()


def test_the_budget_flag_says_it_wins(capsys):
    with pytest.raises(SystemExit):
        build_parser().parse_args(["run", "--help"])
    help_text = " ".join(capsys.readouterr().out.split())
    assert "sets protocol.budget_scale = 'fixed'" in help_text
