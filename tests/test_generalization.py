"""``pcnav generalization``: one sweep per replay rule over a world suite, per clutter class."""

import csv
import dataclasses

import pytest
from sweep_helpers import TINY_WORLD, write_tiny_experiment

from pcnav.cli.main import main
from pcnav.sim.world import load_world
from pcnav.studies.generalization import RULES, clutter_class, plot_generalization

OPEN_WORLD = TINY_WORLD.replace('name = "tiny"', 'name = "open"').replace(
    "walls = [[-0.2, -0.1, 0.2, -0.1]]", "walls = []")


def test_generalization_runs_each_rule_and_tabulates_per_clutter_class(tmp_path, capsys):
    config = write_tiny_experiment(tmp_path)
    (tmp_path / "worlds" / "open.toml").write_text(OPEN_WORLD)
    text = config.read_text().replace('worlds = ["worlds/tiny.toml"]',
                                      'worlds = ["worlds/tiny.toml", "worlds/open.toml"]')
    config.write_text(text.replace("trials = 3", "trials = 2"))
    out = tmp_path / "gen"
    assert main(["generalization", str(config), "--out", str(out), "--workers", "1",
                 "--no-progress"]) == 0
    assert sorted(p.name for p in out.iterdir() if p.is_dir()) == sorted(RULES)
    with open(out / "generalization.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    # RB = 0 runs once (the rules differ only after replay); RB = 1000 under every rule.
    assert {(r["rule"], r["budget"]) for r in rows} == (
        {("paper", "0")} | {(rule, "1000") for rule in RULES})
    for rule_budget in {(r["rule"], r["budget"]) for r in rows}:
        group = {r["clutter"]: r for r in rows if (r["rule"], r["budget"]) == rule_budget}
        assert set(group) == {"no walls", "1 x 0.40 m", "all"}
        # 2 trials x episodes 2-4 per world; the pooled row holds both worlds' episodes.
        assert [int(group[c]["episodes"]) for c in ("no walls", "1 x 0.40 m", "all")] == [6, 6, 12]
        assert int(group["all"]["capped"]) == sum(
            int(group[c]["capped"]) for c in ("no walls", "1 x 0.40 m"))
    table = (out / "generalization.md").read_text()
    assert "| familiarity | 1e3 | **all** | 2 | 12 |" in table
    assert "the cap of 60 actions" in table and "4000" not in table  # the config's cap
    # Rerunning resumes: every trial is stored, so nothing is computed again.
    capsys.readouterr()
    assert main(["generalization", str(config), "--out", str(out), "--workers", "1",
                 "--no-progress", "--rule", "paper"]) == 0
    assert capsys.readouterr().out.count("(stored)") == 4  # 2 worlds x 2 budgets


def test_clutter_class_reads_the_world(tmp_path):
    write_tiny_experiment(tmp_path)
    (tmp_path / "worlds" / "open.toml").write_text(OPEN_WORLD)
    assert clutter_class(load_world(tmp_path / "worlds" / "tiny.toml")) == (1, 0.4)
    assert clutter_class(load_world(tmp_path / "worlds" / "open.toml")) == (0, 0.0)


@pytest.mark.parametrize("rule", ["nope", "Paper"])
def test_an_unknown_rule_is_one_line_exit_2(tmp_path, capsys, rule):
    config = write_tiny_experiment(tmp_path)
    assert main(["generalization", str(config), "--rule", rule, "--out",
                 str(tmp_path / "g")]) == 2
    err = capsys.readouterr().err
    assert f"--rule {rule!r}: expected one of paper, actor-bound, familiarity or config" in err
    assert err.count("\n") == 1 and not (tmp_path / "g").exists()


def test_the_figure_draws_every_rule_per_class():
    rows = [{"rule": rule, "budget": 16_000_000, "clutter": c, "median": m, "q1": m / 2,
             "q3": 2 * m, "capped_share": s}
            for rule, m, s in (("paper", 1.2, 0.2), ("familiarity", 0.5, 0.0))
            for c in ("no walls", "10 x 0.25 m", "all")]
    rows.append({"rule": "paper", "budget": 0, "clutter": "all", "median": 12.0, "q1": 5.0,
                 "q3": 30.0, "capped_share": 0.1})
    fig, (left, right) = plot_generalization(rows)
    assert [t.get_text() for t in left.get_xticklabels()] == ["no walls", "10 x 0.25 m", "all"]
    assert [t.get_text() for t in left.get_legend().get_texts()] == [
        "paper, RB=16e6", "familiarity, RB=16e6"]
    heights = sorted(round(p.get_height(), 6) for p in right.patches)
    assert heights == [0.0, 0.0, 0.0, 20.0, 20.0, 20.0]  # RB = 0 is not drawn
    assert left.get_yscale() == "log"
    assert not right.texts  # some episodes capped: the bars say it
    none = [dict(r, capped_share=0.0) for r in rows]
    assert [t.get_text() for t in plot_generalization(none)[1][1].texts] == [
        "no episode 2-4 capped"]


def test_a_structured_suite_is_grouped_by_kind_and_arena(tmp_path):
    from pcnav.studies.generalization import world_class

    write_tiny_experiment(tmp_path)
    tiny = load_world(tmp_path / "worlds" / "tiny.toml")
    x0, x1, y0, y1 = tiny.arena
    for name, label in (("u-trap-scale2-3", f"u-trap, {x1 - x0:g} x {y1 - y0:g} m"),
                        ("rooms-scale1-1", f"rooms, {x1 - x0:g} x {y1 - y0:g} m"),
                        ("tiny", "1 x 0.40 m"), ("rooms-scale1", "1 x 0.40 m")):
        assert world_class(dataclasses.replace(tiny, name=name))[1] == label
    keys = [world_class(dataclasses.replace(tiny, name=n))[0]
            for n in ("walls-scale2-1", "rooms-scale1-1", "tiny")]
    assert sorted(keys) == [keys[2], keys[1], keys[0]]  # clutter, then scale 1, then 2


def test_one_rule_runs_rb_0_itself_and_counts_lost_episodes(tmp_path):
    config = write_tiny_experiment(tmp_path)
    config.write_text(config.read_text().replace("trials = 3", "trials = 2"))
    out = tmp_path / "gen"
    assert main(["generalization", str(config), "--out", str(out), "--workers", "1",
                 "--no-progress", "--rule", "familiarity", "--rule", "config"]) == 0
    with open(out / "generalization.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert {(r["rule"], r["budget"]) for r in rows} == {
        ("familiarity", "0"), ("familiarity", "1000"), ("config", "1000")}
    # the tiny config's own rule is the paper's: the same trials as RB = 1000 of paper
    paper = tmp_path / "paper"
    assert main(["generalization", str(config), "--out", str(paper), "--workers", "1",
                 "--no-progress", "--rule", "paper"]) == 0
    ours = [r for r in csv.DictReader(open(out / "config" / "episodes.csv"))]
    theirs = [r for r in csv.DictReader(open(paper / "paper" / "episodes.csv"))
              if r["budget"] == "1000"]
    assert [r["actions"] for r in ours] == [r["actions"] for r in theirs]
    episodes = list(csv.DictReader(open(out / "familiarity" / "episodes.csv", newline="")))
    for r in (r for r in rows if r["rule"] == "familiarity"):
        mine = [e for e in episodes if e["budget"] == r["budget"] and int(e["episode"]) >= 2]
        assert int(r["lost"]) == sum(e["capped"] == "1" or float(e["extra_step_ratio"]) > 50
                                     for e in mine)
        assert int(r["contacts"]) == sum(int(e["contacts"]) for e in mine)
