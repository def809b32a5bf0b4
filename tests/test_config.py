"""The typed config: defaults (pcnav/config/schema.py, the docs' configuration keys), TOML
loading, errors naming the key."""

import dataclasses

import pytest

import pcnav.studies.compare_rl_units  # noqa: F401  (registers its [rl] section)
from pcnav.config import Config, load_config, parse_override
from pcnav.errors import ConfigError


def write(tmp_path, text):
    path = tmp_path / "exp.toml"
    path.write_text(text)
    return path


def test_defaults_are_model_md():
    cfg = load_config(None)
    assert (cfg.learning.gamma, cfg.learning.alpha_v, cfg.learning.alpha_q) == (0.95, 0.4, 0.4)
    assert (cfg.place_cells.columns, cfg.place_cells.rows, cfg.place_cells.radius) == (0, 0, 0.16)
    assert cfg.place_cells.spacing == (2.2 / 19, 3.0 / 27)  # the paper's 20 x 28 grid
    assert cfg.place_cells.alpha == 0.001
    assert cfg.replay.threshold == 1e-4 and cfg.replay.max_sequence_events == 1000
    assert cfg.protocol.budgets == [0, 16_000_000] and cfg.protocol.trials == 50
    assert cfg.protocol.max_actions == 4000 and cfg.robot.step == 0.08
    assert (cfg.learning.momentum_same, cfg.learning.momentum_adjacent,
            cfg.learning.momentum_other) == (0.83, 0.06, 0.01)
    assert cfg.world.goal == (0.5, 1.0) and cfg.world.goal_radius == 0.10


def test_every_field_documented():
    for section in dataclasses.fields(Config):
        for f in dataclasses.fields(getattr(Config(), section.name)):
            assert f.metadata.get("doc"), f"{section.name}.{f.name} has no doc"


def test_file_values_and_integral_floats(tmp_path):
    cfg = load_config(write(tmp_path, "[replay]\nthreshold = 2e-4\n[protocol]\n"
                                      "budgets = [0, 16e6]\ntrials = 3\n"))
    assert cfg.replay.threshold == 2e-4
    assert cfg.protocol.budgets == [0, 16_000_000] and isinstance(cfg.protocol.budgets[1], int)
    assert cfg.protocol.trials == 3 and cfg.learning.gamma == 0.95


def test_relative_worlds_resolve_against_config_folder(tmp_path):
    cfg = load_config(write(tmp_path, '[protocol]\nworlds = ["../w/a.toml", "/abs/b.xml"]\n'))
    assert cfg.protocol.worlds == [str((tmp_path.parent / "w/a.toml").resolve()), "/abs/b.xml"]


@pytest.mark.parametrize("text, needle", [
    ("[replay]\nthreshhold = 1\n", "replay.threshhold: unknown key"),
    ("[replays]\n", "unknown section [replays]"),
    ("[rl]\nsteps = 5\n", "[rl] is read by pcnav compare-rl only"),  # a study's own section
    ("[protocol]\ntrials = 0\n", "protocol.trials: must be >= 1"),
    ("[protocol]\nbudgets = [0, -5]\n", "protocol.budgets: must be >= 0"),
    ("[protocol]\ntrials = 'many'\n", "protocol.trials: must be an integer"),
    ("[learning]\nmomentum = 1\n", "learning.momentum: must be true or false"),
    ("[learning]\nactor_rule = 'sgd'\n", "learning.actor_rule: must be one of"),
    ("[learning]\ngamma = 1.5\n", "learning.gamma: must be <= 1.0"),
    ("[world]\ngoal = [1.0]\n", "world.goal: must have 2 items"),
    ("[robot]\nstep = nan\n", "robot.step: must be finite"),
    ("[protocol\n", "not valid TOML"),
])
def test_bad_files_name_file_and_key(tmp_path, text, needle):
    path = write(tmp_path, text)
    with pytest.raises(ConfigError) as err:
        load_config(path)
    assert str(path) in str(err.value) and needle in str(err.value)
    assert "\n" not in str(err.value)


def test_missing_file(tmp_path):
    with pytest.raises(ConfigError, match="no such file"):
        load_config(tmp_path / "absent.toml")


def test_overrides_are_checked_like_file_values(tmp_path):
    cfg = load_config(write(tmp_path, "[protocol]\ntrials = 3\n"),
                      ["protocol.trials=7", "robot.motion=dynamic", "robot.shape=body",
                       "replay.threshold=0.5"])
    assert (cfg.protocol.trials, cfg.robot.motion, cfg.replay.threshold) == (7, "dynamic", 0.5)
    with pytest.raises(ConfigError, match="robot.motion: must be one of"):
        load_config(None, ["robot.motion=flying"])
    with pytest.raises(ConfigError, match="expected section.key=value"):
        parse_override("trials=3")


def test_round_trip_through_dict():
    cfg = load_config(None, ["learning.momentum=false"])
    assert load_config(None) != cfg
    again = cfg.replace("learning", momentum=False)
    assert again == cfg and again.to_dict() == cfg.to_dict()


def test_pcnav_config_prints_a_config_that_loads_back(tmp_path, capsys):
    from pcnav.cli.main import main

    assert main(["config", "--set", "replay.threshold=0.002", "--set", "protocol.trials=3"]) == 0
    printed = capsys.readouterr().out
    assert "threshold = 0.002  # T: only connections c_ij > T are replayed" in printed
    again = load_config(write(tmp_path, printed))
    assert again.replay.threshold == 0.002 and again.protocol.trials == 3
    assert again.to_dict() | {"protocol": None} == load_config(
        None, ["replay.threshold=0.002"]).to_dict() | {"protocol": None}
    assert main(["config", str(tmp_path / "absent.toml")]) == 2
    assert "absent.toml: no such file" in capsys.readouterr().err


def test_pcnav_config_prints_a_study_config_with_its_section(tmp_path, capsys):
    from pcnav.cli.main import main
    from pcnav.studies.compare_rl_units import load_study

    assert main(["config", "compare_rl", "--set", "rl.seeds=2"]) == 0
    printed = capsys.readouterr().out
    assert "[rl]  # The ``[rl]`` section of a compare-rl config" in printed
    path = tmp_path / "printed.toml"
    path.write_text(printed)
    assert load_study(path) == load_study("compare_rl", ["rl.seeds=2"])
