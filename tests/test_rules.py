"""Rules between config keys, refused when the config is loaded: one line naming the file
(and the flag or --set that broke the rule) and the keys, exit 2, no results folder; and
a folder left by a run that stored no trial does not block the corrected rerun."""

import pytest
from sweep_helpers import TINY_CONFIG, write_tiny_experiment

import pcnav.studies.change_config  # noqa: F401  (registers its [change] section)
import pcnav.studies.compare_rl_units  # noqa: F401  (registers its [rl] section)
from pcnav.cli.main import main
from pcnav.config import STUDY_SECTIONS, bundled, load_config
from pcnav.errors import ConfigError
from pcnav.experiment.store import ResultStore
from pcnav.experiment.trial import Session
from pcnav.files import tomllib

DYNAMIC = ["--motion", "dynamic", "--set", "robot.shape=body"]


@pytest.mark.parametrize("config_text, flags, expected", [
    (TINY_CONFIG, ["--motion", "dynamic"],
     "tiny.toml with --motion dynamic: robot.motion, robot.shape: dynamic motion drives the "
     "wheeled robot, which needs robot.shape = \"body\": use table1_dynamic, or add "
     "--set robot.shape='\"body\"'"),
    (TINY_CONFIG.replace('motion = "kinematic"', 'motion = "dynamic"'), [],
     "tiny.toml: robot.motion, robot.shape: dynamic motion"),
    (TINY_CONFIG, [*DYNAMIC, "--set", "robot.body_radius=0.03"],
     "with --motion dynamic --set robot.body_radius=0.03: robot.motion, robot.body_radius: "
     "dynamic motion drives the URDF body of radius 0.045 m"),
    (TINY_CONFIG, ["--set", "robot.step=0.3"],
     "with --set robot.step=0.3: robot.ray_range, robot.step, robot.margin: the mask's rays "
     "must reach past one step and the clearance: robot.ray_range must be > 0.32 m"),
    (TINY_CONFIG, ["--set", "robot.shape=body", "--set", "robot.ray_range=0.1"],
     "robot.ray_range, robot.step, robot.body_radius, robot.margin: the mask's rays"),
    (TINY_CONFIG, ["--set", "robot.step=0"], "--set robot.step=0: robot.step: must be > 0"),
    (TINY_CONFIG, [*DYNAMIC, "--set", "robot.time_step=0"], "robot.time_step: must be > 0"),
    (TINY_CONFIG, ["--set", "robot.wheel_slip=0.01"],
     "robot.wheel_slip, robot.motion: odometry noise needs robot.motion = \"dynamic\""),
    (TINY_CONFIG, ["--set", "robot.encoder_noise=0.01"], "robot.encoder_noise, robot.motion"),
    (TINY_CONFIG, ["--set", "robot.noise_levels=[0.01]"], "robot.noise_levels, robot.motion"),
    (TINY_CONFIG, ["--budget", "1e19"],
     "with --budget 1e19: protocol.budgets: 1e+19 does not fit in 64 bits"),
    (TINY_CONFIG, ["--budget", "1e300"], "protocol.budgets: 1e+300 does not fit in 64 bits"),
    (TINY_CONFIG.replace("trials = 3", "trials = 1e20"), [],
     "tiny.toml: protocol.trials: 1e+20 does not fit in 64 bits"),
    (TINY_CONFIG, ["--set", "protocol.max_actions=1e19"], "protocol.max_actions: 1e+19"),
    (TINY_CONFIG, ["--set", "robot.shape=body", "--set", "robot.body_radius=0.1"],
     "robot.footprint_rays, robot.body_radius, robot.side_margin, world.wall_thickness: the "
     "footprint's rays lie 17.1 mm apart, farther than a wall is thick (10 mm), so a wall end "
     "could slip between them: robot.footprint_rays must be >= 25"),
    (TINY_CONFIG, ["--set", "robot.shape=body", "--set", "world.wall_thickness=0"],
     "world.wall_thickness: the footprint's rays lie 10 mm apart"),
    (TINY_CONFIG, ["--set", "robot.sensor_height=0.2"],
     "robot.sensor_height, robot.wall_height: the mask's rays run at robot.sensor_height"),
    (TINY_CONFIG, [*DYNAMIC, "--set", "robot.max_speed=0"],
     "robot.motion, robot.max_speed: dynamic motion needs robot.max_speed > 0"),
    (TINY_CONFIG, [*DYNAMIC, "--set", "robot.stop_speed=0"], "robot.motion, robot.stop_speed"),
    (TINY_CONFIG, [*DYNAMIC, "--set", "robot.time_step=0.5"],
     "robot.time_step, robot.max_speed, robot.step: one physics step at top speed"),
    (TINY_CONFIG, [*DYNAMIC, "--set", "robot.time_step=0.1"],
     "robot.time_step, robot.max_turn_rate: one physics step at the top turn rate"),
    (TINY_CONFIG, ["--set", "robot.point_radius=0.02"],
     "robot.point_radius, robot.margin: the point robot's contact sphere must be smaller"),
    (TINY_CONFIG, [*DYNAMIC, "--set", "robot.turn_tolerance=0.5"],
     "robot.motion, robot.turn_tolerance: a turn must end nearer its heading"),
    (TINY_CONFIG, [*DYNAMIC, "--set", "robot.drive_tolerance=0.1"],
     "robot.drive_tolerance, robot.step: a drive would end before it began"),
    (TINY_CONFIG, [*DYNAMIC, "--set", "robot.action_timeout=0.1"],
     "robot.action_timeout, robot.step, robot.max_speed: an action is cut off"),
    (TINY_CONFIG, ["--set", "replay.bound_rule=shift"],
     "replay.bound_rule, replay.actor_bound: the 'shift' rule keeps the actor within "
     "actor_bound, which is 0 (unbounded): set replay.actor_bound > 0"),
    (TINY_CONFIG, ["--set", "replay.bound_rule=shift", "--set", "replay.actor_bound=10",
                   "--set", "replay.strategy=experience"],
     "replay.bound_rule, replay.strategy: the 'shift' rule is applied by the path-matrix "
     "replay kernel only, not by 'experience' replay"),
    (TINY_CONFIG, ["--set", "replay.follow_policy=true", "--set", "replay.strategy=reverse"],
     "replay.follow_policy, replay.strategy: draws that follow the actor are made by forward "
     "path-matrix replay ('path-matrix', 'johnson-redish'), not by 'reverse' replay"),
])
def test_a_broken_rule_is_one_line_exit_2_and_no_results_folder(
        tmp_path, capsys, config_text, flags, expected):
    config = write_tiny_experiment(tmp_path, config_text)
    out = tmp_path / "out"
    assert main(["run", str(config), "--out", str(out), "--no-progress", *flags]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1, err
    assert err.startswith(f"pcnav: error: {config}") and expected in err, err
    assert not out.exists()


def test_every_bundled_config_keeps_the_rules_and_the_hints_name_bundled_configs():
    for path in bundled.configs().values():
        sections = tomllib.loads(path.read_text(encoding="utf-8"))
        load_config(path, study=next((s for s in STUDY_SECTIONS if s in sections), None))
    cfg = load_config("table1_dynamic")
    assert (cfg.robot.motion, cfg.robot.shape) == ("dynamic", "body")
    assert cfg.robot.body_radius == 0.05
    noisy = load_config("odometry_noise")
    assert noisy.robot.motion == "dynamic" and noisy.robot.noise_levels


def test_config_replace_keeps_the_rules():
    with pytest.raises(ConfigError, match="robot.motion, robot.shape"):
        load_config(None).replace("robot", motion="dynamic")


def test_a_folder_with_no_stored_trial_takes_the_corrected_config(tmp_path, capsys,
                                                                  monkeypatch):
    """A run that fails before its first trial (here: in the trial itself) leaves a store
    with no trial; the rerun with another config runs into it."""
    config = write_tiny_experiment(tmp_path)
    out = tmp_path / "out"
    argv = ["run", str(config), "--out", str(out), "--trials", "1", "--budget", "0",
            "--workers", "1", "--no-progress", "--no-figures"]

    def fails(*args):
        raise ConfigError("the trial failed")

    with monkeypatch.context() as patch:
        patch.setattr(Session, "run_trial", fails)
        assert main(argv) == 2
    assert (out / "results.sqlite").is_file()
    capsys.readouterr()
    assert main([*argv, "--set", "learning.gamma=0.9"]) == 0
    with ResultStore(out / "results.sqlite") as store:
        assert len(store.stored_keys()) == 1
    # Once a trial is stored, a different config is refused as before.
    assert main([*argv, "--set", "learning.gamma=0.8"]) == 2
    assert "holds results of a different config" in capsys.readouterr().err
