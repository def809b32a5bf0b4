"""Table I: medians and quartiles of known numbers, the paper's values, the files."""

import csv

import pytest

from pcnav.report.tables import (
    format_budget,
    paper_value,
    summarize,
    summary_line,
    table1_markdown,
    table_name,
    write_table1,
)


def _row(world, budget, trial, episode, ratio, capped=False):
    return {"world": world, "budget": budget, "trial": trial, "episode": episode,
            "start": episode, "extra_step_ratio": ratio, "capped": capped}


def _rows():
    rows = []
    # M000, start 2, budget 16e6: ratios 1, 2, 3, 4 -> median 2.5, Q1 1.75, Q3 3.25.
    for t, ratio in enumerate([4.0, 1.0, 3.0, 2.0]):
        rows.append(_row("M000", 16_000_000, t, 2, ratio, capped=(t == 0)))
    # M000, start 2, budget 0: ratios 10, 20, 30 -> median 20, Q1 15, Q3 25.
    for t, ratio in enumerate([30.0, 10.0, 20.0]):
        rows.append(_row("M000", 0, t, 2, ratio))
    # a world of our own, listed first in the config
    rows.append(_row("tiny", 0, 0, 1, 0.5))
    return rows


def test_summaries_are_medians_and_quartiles_of_the_extra_step_ratio():
    by_key = {(s["world"], s["start"], s["budget"]): s for s in summarize(_rows())}
    s = by_key["M000", 2, 16_000_000]
    assert (s["median"], s["q1"], s["q3"], s["iqr"]) == (2.5, 1.75, 3.25, 1.5)
    assert s["trials"] == 4 and s["capped"] == 1 and s["paper"] == pytest.approx(1.054)
    s = by_key["M000", 2, 0]
    assert (s["median"], s["q1"], s["q3"], s["capped"]) == (20.0, 15.0, 25.0, 0)
    assert s["paper"] == pytest.approx(10.338)
    assert by_key["tiny", 1, 0]["paper"] is None


def test_summaries_follow_the_config_world_order_then_start_then_budget():
    keys = [(s["world"], s["start"], s["budget"]) for s in summarize(_rows(), ["tiny", "M000"])]
    assert keys == [("tiny", 1, 0), ("M000", 2, 0), ("M000", 2, 16_000_000)]
    assert [s["world"] for s in summarize(_rows())][0] == "M000"  # by name without an order


def test_paper_values_cover_the_three_mazes_and_the_authors_open_maze():
    assert paper_value("M000", 1, 0) == 11.750
    assert paper_value("M204", 4, 16_000_000) == 1.461
    assert paper_value("M104", 3, 0) == 13.609
    assert paper_value("open", 2, 16_000_000) == paper_value("M000", 2, 16_000_000)
    assert paper_value("M000", 2, 1000) is None
    assert paper_value("M000", 5, 0) is None
    assert paper_value("M999", 1, 0) is None


def test_budgets_print_short():
    assert [format_budget(b) for b in (0, 1000, 16_000_000, 1500, 250)] == \
        ["0", "1e3", "16e6", "1500", "250"]


def test_markdown_puts_ours_beside_the_papers():
    md = table1_markdown(summarize(_rows(), ["tiny", "M000"]))
    lines = md.splitlines()
    assert lines[0] == ("| world:start | RB=0 median [Q1, Q3] | RB=0 paper "
                        "| RB=16e6 median [Q1, Q3] | RB=16e6 paper |")
    row = next(line for line in lines if line.startswith("| M000:2 |"))
    assert "20.000 [15.000, 25.000] (n=3)" in row and "10.338" in row
    assert "2.500 [1.750, 3.250] (n=4, 1 capped)" in row and "1.054" in row
    tiny = next(line for line in lines if line.startswith("| tiny:1 |"))
    assert tiny.count("|") == 6  # empty cells for the missing budget, no paper value
    assert lines.index(tiny) < lines.index(row)
    assert len(lines) == 2 + 2 + 2  # header, rule, one row per world:start, blank, note


def test_a_table_of_custom_worlds_is_named_after_the_experiment_without_a_paper_column(
        tmp_path):
    rows = [r for r in _rows() if r["world"] == "tiny"]
    md = table1_markdown(summarize(rows))
    assert md.splitlines()[0] == "| world:start | RB=0 median [Q1, Q3] |"
    assert "paper" not in md
    assert table_name(["tiny"], "my_experiment") == "my_experiment"
    assert table_name(["M000", "open", "M204"], "my_experiment") == "table1"
    assert table_name(["M000", "tiny"], "mixed") == "mixed"
    md_path, csv_path = write_table1(rows, tmp_path, name="my_experiment")
    assert (md_path.name, csv_path.name) == ("my_experiment.md", "my_experiment.csv")


def test_write_table1_files(tmp_path):
    md, table = write_table1(_rows(), tmp_path, ["M000", "tiny"])
    assert md.read_text().startswith("| world:start |")
    with table.open() as handle:
        records = list(csv.DictReader(handle))
    assert [r["world"] for r in records] == ["M000", "M000", "tiny"]
    assert records[1]["budget"] == "16000000" and float(records[1]["iqr"]) == 1.5
    assert records[2]["paper"] == ""


def test_summary_line_names_the_group_and_its_medians():
    rows = [r for r in _rows() if r["world"] == "M000" and r["budget"] == 16_000_000]
    line = summary_line("M000", 16_000_000, rows)
    assert line == ("M000 RB=16e6: 4 trials, median extra step ratio start 2: 2.50; "
                    "1/4 episodes capped")
    rows = [dict(r, start=s, episode=s) for s in (1, 2) for r in rows]
    assert "ratio starts 1-2: 2.50 / 2.50; 2/8 episodes capped" in summary_line("M000", 0, rows)


def test_the_table_says_what_the_cap_was():
    md = table1_markdown(summarize(_rows()), cap=60)
    assert "capped: episodes stopped at the cap of 60 actions" in md
    assert "cap of" not in table1_markdown(summarize(_rows()))


def test_a_progress_bar_off_a_terminal_is_redrawn_seldom(capsys):
    from pcnav.report.progress import LOG_INTERVAL, advance, progress_bar, redraw_interval

    assert redraw_interval() == LOG_INTERVAL  # pytest's captured stderr is no terminal
    import time

    bar = progress_bar(30, "trial")
    for _ in range(30):  # 0.6 s: a terminal's bar would be redrawn some 6 times
        time.sleep(0.02)
        advance(bar)
    bar.close()
    err = capsys.readouterr().err
    assert err.count("\r") <= 2 and "30/30" in err  # its first draw and its final line
