"""Structured world suites (issue 25, item 4): ``pcnav world suite --structured`` and the
recipes' names, which say their scale."""

import os
import re

import numpy as np
import pytest
from sweep_helpers import refused

from pcnav.cli.main import main
from pcnav.config import RobotConfig, footprint_of, world_file
from pcnav.sim.recipes import MAX_PER_KIND, large, rooms, serpentine, structured_suite, u_trap
from pcnav.sim.world import load_world

SHIPPED = world_file("suite-structured-tuning/rooms-scale1-1").parent


def layout(world) -> bytes:
    return b"".join(np.asarray(getattr(world, k), dtype=float).tobytes()
                    for k in ("arena", "walls", "starts", "goal"))


def test_a_recipes_name_says_its_scale_when_not_1():
    assert rooms(901).name == "rooms2x2-seed901"
    assert rooms(901, scale=2).name == "rooms2x2-scale2-seed901"
    assert serpentine(3, scale=1.5).name == "serpentine4-scale1.5-seed3"
    assert u_trap(4, scale=2).name == "utrap-scale2-seed4"
    assert large(1, scale=1, walls=3).name == "large3-seed1"
    assert large(1, walls=3).name == "large3-scale2-seed1"  # large: scale 2 by default
    assert rooms(901, name="mine").name == "mine"


def test_a_suites_seeds_are_its_own_and_its_names_unique():
    five, one = structured_suite(11), structured_suite(11, per_kind=1)
    assert len(five) == 40 and len({m.name for m in five}) == 40
    assert {(m.kind, m.scale) for m in five} == {
        (k, s) for k in ("rooms", "serpentine", "u-trap", "walls") for s in (1, 2)}
    assert all(m in five for m in one)  # fewer per kind: the first worlds of a larger suite
    widest = {m.seed for m in structured_suite(11, MAX_PER_KIND)}
    assert len(widest) == 1000 and widest == set(range(11000, 12000))
    assert not widest & {m.seed for m in structured_suite(12, MAX_PER_KIND)}


def test_the_suite_is_seeded_valid_and_remade_by_its_readme(tmp_path, capsys):
    out = tmp_path / "s11"
    assert main(["world", "suite", "--structured", "--seed", "11", "--per-kind", "1",
                 "--out", str(out)]) == 0
    files = sorted(p.name for p in out.glob("*.toml"))
    assert len(files) == 8
    umask = os.umask(0)
    os.umask(umask)
    assert out.stat().st_mode & 0o777 == 0o777 & ~umask  # as mkdir makes it, not private
    for name in files:  # same seed, same files: those of the shipped tuning suite
        assert (out / name).read_bytes() == (SHIPPED / name).read_bytes(), name
    point, body = (footprint_of(RobotConfig(shape=s)) for s in ("point", "body"))
    worlds = [load_world(out / name, footprint=fp) for name in files for fp in (point, body)]
    assert len({w.name for w in worlds}) == 8  # loading validates: every start reaches the goal
    readme = (out / "README.md").read_text()
    command = re.search(r"`pcnav (world recipe u-trap [^`]*)`", readme).group(1).split()
    command[command.index("--out") + 1] = str(tmp_path / "one.toml")
    assert main(command) == 0
    assert (tmp_path / "one.toml").read_bytes() == (out / "u-trap-scale1-1.toml").read_bytes()
    other = tmp_path / "s12"
    assert main(["world", "suite", "--structured", "--seed", "12", "--per-kind", "1",
                 "--out", str(other)]) == 0
    assert not {layout(load_world(p)) for p in out.glob("*.toml")} & {
        layout(load_world(p)) for p in other.glob("*.toml")}  # different seeds: disjoint


def test_the_shipped_tuning_suite_is_what_its_readme_says():
    readme = (SHIPPED / "README.md").read_text()
    assert "`pcnav world suite --structured --seed 11 --out suite-structured-tuning`" in readme
    assert sorted(p.stem for p in SHIPPED.glob("*.toml")) == sorted(
        m.name for m in structured_suite(11))
    for m in structured_suite(11):
        assert f"`pcnav world recipe {m.command()} --out {m.name}.toml`" in readme


@pytest.mark.parametrize("argv, expected", [
    (["--per-kind", "2"], "--per-kind: only a --structured suite has kinds"),
    (["--structured", "--per-kind", "0"], "--per-kind must be 1-125"),
    (["--structured", "--seed", "-1"], "--seed must be >= 0"),
])
def test_bad_suite_requests_are_refused(tmp_path, capsys, argv, expected):
    seed = [] if "--seed" in argv else ["--seed", "1"]
    refused(capsys, ["world", "suite", *seed, *argv, "--out", str(tmp_path / "s")], expected)
    assert not list(tmp_path.iterdir())
