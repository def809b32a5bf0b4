"""``pcnav run`` as a user meets it: outputs, flags, and bad input (one line, exit 2,
nothing written)."""

import csv

import pytest
from sweep_helpers import TINY_CONFIG, write_tiny_experiment

from pcnav.cli.main import main
from pcnav.cli.run import flag_overrides
from pcnav.config import load_config


def test_a_run_writes_every_output_and_says_where(tmp_path, capsys):
    config = write_tiny_experiment(tmp_path)
    out = tmp_path / "out"
    assert main(["run", str(config), "--out", str(out), "--trials", "1", "--workers", "1"]) == 0
    captured = capsys.readouterr()
    # tiny is none of the paper's mazes: its table is named after the experiment
    for name in ("results.sqlite", "episodes.csv", "tiny.md", "tiny.csv", "config.toml"):
        assert (out / name).is_file() and str(out / name) in captured.out
    summaries = [line for line in captured.out.splitlines() if line.startswith("tiny RB=")]
    assert [s.split(":")[0] for s in summaries] == ["tiny RB=0", "tiny RB=1e3"]
    assert "1 running" in captured.err  # the progress bar counts the trials in flight
    assert captured.err.count("100%") == 1  # and draws its last line once
    pngs = sorted(p.name for p in (out / "figures").glob("*.png"))
    assert pngs == ["tiny_fig5_optimal_paths.png", "tiny_fig6_extra_step_ratio.png",
                    "tiny_fig7_trajectories.png", "tiny_path_matrix_value.png"]
    assert all((out / "figures" / p).read_bytes()[:4] == b"\x89PNG" for p in pngs)
    with (out / "tiny.csv").open() as handle:
        table = list(csv.DictReader(handle))
    assert [(r["start"], r["budget"]) for r in table] == \
        [(s, b) for s in "1234" for b in ("0", "1000")]


def test_the_default_folder_is_results_slash_the_config_stem(tmp_path, monkeypatch, capsys):
    config = write_tiny_experiment(tmp_path)
    monkeypatch.chdir(tmp_path)
    assert main(["run", "tiny.toml", "--trials", "1", "--budget", "0", "--workers", "1",
                 "--no-figures", "--no-progress"]) == 0
    assert (tmp_path / "results" / "tiny" / "episodes.csv").is_file()
    # Nothing written anywhere else: beside the config and its worlds, only results/tiny.
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results", config.name, "worlds"]
    assert [p.name for p in (tmp_path / "results").iterdir()] == ["tiny"]


def test_flags_become_config_values(tmp_path, monkeypatch):
    config = write_tiny_experiment(tmp_path)
    monkeypatch.chdir(tmp_path / "worlds")
    from pcnav.cli.main import build_parser
    args = build_parser().parse_args(
        ["run", str(config), "--trials", "7", "--seed", "3", "--motion", "dynamic",
         "--world", "tiny.toml", "--world", "other.toml", "--budget", "0", "--budget", "16e6",
         "--set", "protocol.trials=2", "--set", "learning.gamma=0.9",
         "--set", "robot.shape=body"])
    cfg = load_config(config, flag_overrides(args))
    assert cfg.protocol.trials == 7  # flags come after --set
    assert (cfg.protocol.seed, cfg.robot.motion, cfg.learning.gamma) == (3, "dynamic", 0.9)
    assert cfg.protocol.worlds == [str(tmp_path / "worlds" / "tiny.toml"),
                                   str(tmp_path / "worlds" / "other.toml")]
    assert cfg.protocol.budgets == [0, 16_000_000]


BAD_WORLD = "name = 'bad'\narena = [-0.5, 0.5, -0.5, 0.5]\ngoal = [0.2, 0.3]\n" \
            "starts = [[0.5, 0.5]]\nwalls = []\n"


@pytest.mark.parametrize("config_text, flags, expected", [
    (TINY_CONFIG + "bogus = 1\n", [], "robot.bogus: unknown key"),
    (TINY_CONFIG.replace("trials = 3", 'trials = "many"'), [], "protocol.trials: must be an "
                                                               "integer"),
    (TINY_CONFIG.replace("tiny.toml", "missing.toml"), [], "missing.toml: no such file"),
    (TINY_CONFIG.replace("tiny.toml", "bad.toml"), [], "bad.toml: start 1"),
    (TINY_CONFIG, ["--budget", "-5"], "protocol.budgets: must be >= 0, not -5"),
    (TINY_CONFIG, ["--budget", "lots"], "--budget 'lots': not a number"),
    (TINY_CONFIG, ["--trials", "0"], "protocol.trials: must be >= 1, not 0"),
    (TINY_CONFIG, ["--motion", "flying"], "robot.motion: must be one of"),
    (TINY_CONFIG + "[oops\n", [], "not valid TOML"),
    (TINY_CONFIG, ["--set", "nonsense"], "--set 'nonsense': expected section.key=value"),
    (TINY_CONFIG, ["--set", "learning.nope=1"], "learning.nope: unknown key"),
    (TINY_CONFIG, ["--workers", "0"], "--workers 0: must be >= 1"),
    (TINY_CONFIG, ["--workers", "100000"], "--workers 100000: must be <= 256"),
    (TINY_CONFIG, ["--budget", "0", "--budget", "0"], "protocol.budgets: repeated budget"),
    (TINY_CONFIG, ["--world", "nowhere.xml"], "nowhere.xml: no such file"),
])
def test_bad_input_is_one_line_exit_2_and_writes_nothing(tmp_path, capsys, config_text, flags,
                                                         expected):
    config = write_tiny_experiment(tmp_path, config_text)
    (tmp_path / "worlds" / "bad.toml").write_text(BAD_WORLD)
    out = tmp_path / "out"
    assert main(["run", str(config), "--out", str(out), "--no-progress", *flags]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1, err
    assert err.startswith("pcnav: error: ") and expected in err
    assert "Traceback" not in err
    assert not out.exists()


def test_a_missing_config_file_is_named(tmp_path, capsys):
    assert main(["run", str(tmp_path / "none.toml"), "--out", str(tmp_path / "out")]) == 2
    assert "none.toml: no such file" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()
