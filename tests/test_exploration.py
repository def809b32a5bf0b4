"""The exploration walk before episode 1 (protocol.explore_patience): reward-free, it
teaches only the path matrix, ends by its own rule and is stored with its trial."""

import numpy as np
from sweep_helpers import stored_tiny_run, write_tiny_experiment

from pcnav.config import load_config
from pcnav.experiment.store import ResultStore
from pcnav.experiment.trial import EXPLORATION, Session, TrialRun, explore_rng, run_episode


def tiny_run(tmp_path, patience: int) -> TrialRun:
    config = write_tiny_experiment(tmp_path)
    cfg = load_config(config, [f"protocol.explore_patience={patience}"])
    session = Session(cfg)
    return TrialRun(session, cfg.protocol.worlds[0], 1000, 0)


def test_the_walk_teaches_the_path_matrix_and_nothing_else(tmp_path):
    walked, still = tiny_run(tmp_path, 40), tiny_run(tmp_path, 0)
    walked.explore()
    still.explore()
    assert still.exploration is None and not still.path_matrix.values.any()
    assert not walked.learner.V.any() and not walked.learner.Q.any()  # no reward yet
    assert (walked.path_matrix.values != 0).sum() > 50
    assert walked.exploration["actions"] > 40 and walked.exploration["contacts"] == 0
    assert 0 < walked.exploration["cells_seen"] <= len(walked.cells)
    first, values = dict(walked.exploration), walked.path_matrix.values.copy()
    walked.explore()  # once per trial: a second call walks no further
    assert walked.exploration == first
    assert np.array_equal(walked.path_matrix.values, values)


def test_the_walk_ends_once_patience_actions_fire_no_new_cell(tmp_path):
    run = tiny_run(tmp_path, 25)
    record = run_episode(run.sim, run.cells, run.learner, run.path_matrix, run.world,
                         run.world.starts[0], 10_000, explore_rng(run.seed_seq), patience=25)
    firsts = []  # the actions at which some cell fired for the first time
    seen = np.zeros(len(run.cells), dtype=bool)
    for k, xy in enumerate(record["true_xy"]):  # kinematic point robot: pose = true pose
        idx = run.cells.activations(xy)[0]
        if k > 0 and not seen[idx].all():
            firsts.append(k)
        seen[idx] = True
    assert record["actions"] == firsts[-1] + 25  # 25 quiet actions after the last new cell
    assert np.diff([0, *firsts]).max() < 25  # and never 25 before that
    assert record["cells_seen"] == seen.sum() and not record["reached_goal"]


def test_a_stored_trial_keeps_its_walk_and_reruns_draw_for_draw(tmp_path):
    first, again = tiny_run(tmp_path, 30), tiny_run(tmp_path / "again", 30)
    records = [[], []]
    for run, actions in zip((first, again), records, strict=True):
        for k in range(4):
            actions.append(run.episode(k)["actions"])
            if k < 3:
                run.replay()
    assert records[0] == records[1] and first.exploration == again.exploration
    out = stored_tiny_run(tmp_path / "run", "--set", "protocol.explore_patience=30")
    with ResultStore.read(out / "results.sqlite") as store:
        stored = store.load_trial("tiny", 1000, 0)
    assert stored.snapshot["exploration"].tolist() == [first.exploration[k] for k in EXPLORATION]
    assert [e.actions for e in stored.episodes] == records[0]


def test_the_walk_can_wait_in_proportion_to_the_place_cells(tmp_path):
    from pcnav.config import ProtocolConfig, world_patience

    fixed, scaled = ProtocolConfig(explore_patience=3000), ProtocolConfig(
        explore_patience=3000, explore_scale="place_cells")
    assert world_patience(fixed, 2145) == 3000 == world_patience(scaled, 560)
    assert world_patience(scaled, 2145) == 11491  # 3000 x 2145 / 560 = 11,491.07
    assert world_patience(scaled, 1050) == 5625  # 5,625 exactly
    config = write_tiny_experiment(tmp_path)
    cfg = load_config(config, ["protocol.explore_patience=200",
                               "protocol.explore_scale='place_cells'"])
    run = TrialRun(Session(cfg), cfg.protocol.worlds[0], 1000, 0)
    patience = world_patience(cfg.protocol, len(run.cells))
    assert patience != 200
    run.explore()
    alone = tiny_run(tmp_path / "alone", 0)
    record = run_episode(alone.sim, alone.cells, alone.learner, alone.path_matrix, alone.world,
                         alone.world.starts[0], 100 * len(alone.cells),
                         explore_rng(run.seed_seq), patience=patience)
    assert run.exploration["actions"] == record["actions"]
