"""A tiny experiment for the end-to-end tests of ``pcnav run``: a 1 m x 1 m world with
one wall, a coarse place-cell grid, short caps and small replay budgets."""

from pathlib import Path

TINY_WORLD = """\
name = "tiny"
arena = [-0.5, 0.5, -0.5, 0.5]
goal = [0.2, 0.3]
goal_radius = 0.1
wall_thickness = 0.01
starts = [[0.38, -0.38], [-0.38, -0.38], [-0.38, 0.1], [0.38, 0.1]]
walls = [[-0.2, -0.1, 0.2, -0.1]]
"""

TINY_CONFIG = """\
[protocol]
worlds = ["worlds/tiny.toml"]
budgets = [0, 1000]
trials = 3
max_actions = 60

[place_cells]
columns = 10
rows = 10
radius = 0.16

[robot]
motion = "kinematic"
shape = "point"
"""


def write_tiny_experiment(folder: Path, config: str = TINY_CONFIG) -> Path:
    """Write worlds/tiny.toml and tiny.toml into ``folder``; returns the config's path."""
    (folder / "worlds").mkdir(parents=True, exist_ok=True)
    (folder / "worlds" / "tiny.toml").write_text(TINY_WORLD)
    path = folder / "tiny.toml"
    path.write_text(config)
    return path


def without_seconds(csv_path: Path) -> list[str]:
    """episodes.csv with its timing column dropped."""
    lines = csv_path.read_text().splitlines()
    column = lines[0].split(",").index("seconds")
    return [",".join(v for i, v in enumerate(line.split(",")) if i != column) for line in lines]


def stored_tiny_run(folder: Path, *flags: str) -> Path:
    """A real, quiet ``pcnav run`` of the tiny experiment (one worker, no figures) into
    ``folder/results``, with extra ``flags``; returns the results folder."""
    from pcnav.cli.main import main

    out = folder / "results"
    assert main(["run", str(write_tiny_experiment(folder)), "--out", str(out), "--workers", "1",
                 "--no-figures", "--no-progress", *flags]) == 0
    return out


def refused(capsys, argv: list[str], *expected: str) -> str:
    """``pcnav argv`` exits 2 with one line on stderr, pcnav's error, holding ``expected``;
    returns that stderr."""
    from pcnav.cli.main import main

    assert main(argv) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and err.startswith("pcnav: error: "), err
    for text in expected:
        assert text in err, err
    return err
