"""The hostile-user cases of issue 29 in one command: ``.venv/bin/python tests/redteam.py``.

Every case is a test of the suite, listed below by the issue's item; the script runs
them all in one pytest session, prints a line per item (its cases and how many
failed) and the total, and exits 0 only when no case failed. A parametrized test
counts each of its parameters as a case.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

CASES = {
    "1 a run into a user's folder overwrites its files": [
        "test_output_folder.py::test_a_users_folder_is_refused_and_left_as_it_was",
        "test_output_folder.py::test_every_writer_into_a_folder_keeps_the_contract",
        "test_output_folder.py::test_an_empty_folder_and_an_earlier_pcnavs_folder_stay_usable",
        "test_output_folder.py::test_a_refused_run_into_a_new_folder_leaves_no_folder",
        "test_output_folder.py::test_a_run_in_a_subfolder_makes_a_study_folder_not_a_run_"
        "folder"],
    "2 the sweep of temporaries deletes a user's dot-files": [
        "test_output_folder.py::test_the_sweep_of_temporaries_takes_only_its_own_of_ended_"
        "processes",
        "test_faults.py::test_temporaries_a_killed_figure_writer_left_are_removed"],
    "3 a config named episodes.toml writes over episodes.csv": [
        "test_output_folder.py::test_a_config_named_episodes_cannot_write_over_episodes_csv"],
    "4 /dev/zero, a FIFO or a huge or dense CSV as the place-cell layout": [
        "test_inputs.py::test_a_place_cell_file_that_cannot_be_a_layout_is_refused_naming_key_"
        "and_file",
        "test_inputs.py::test_a_world_naming_a_fifo_as_its_cells_is_refused_naming_the_world",
        "test_inputs.py::test_a_uniform_grid_too_dense_for_a_path_matrix_is_refused"],
    "5 workers outlive SIGKILL, SIGHUP, SIGQUIT of their parent": [
        "test_workers.py::test_no_worker_outlives_its_parent"],
    "6 world generate silent off a terminal; --min-distance nan": [
        "test_world_cli.py::test_generate_says_what_it_is_doing_also_off_a_terminal",
        "test_world_cli.py::test_impossible_generate_requests_exit_2"],
    "7 compare over runs of other seeds": [
        "test_compare.py::test_two_folders_of_other_trials_are_refused"],
    "8 capped episodes better than optimal; the cap unsaid": [
        "test_inputs.py::test_a_max_actions_below_a_starts_optimum_is_refused_up_front",
        "test_report.py::test_the_table_says_what_the_cap_was",
        "test_generalization.py::test_generalization_runs_each_rule_and_tabulates_per_clutter_"
        "class"],
    "9 accepted without a word (XML 1_0, fps, Gym max_actions, step after truncation, "
    "cells outside the arena, --name, a repeated --level)": [
        "test_inputs.py::test_an_xml_number_with_an_underscore_is_refused",
        "test_animate.py::test_bad_input_is_one_line_exit_2_and_writes_nothing",
        "test_envs.py::test_misuse_of_the_constructor_is_one_line_naming_the_argument",
        "test_envs.py::test_stepping_after_a_time_limit_of_gym_make_is_an_error",
        "test_compare.py::test_bad_input_is_one_line_exit_2",
        "test_inputs.py::test_a_repeated_noise_level_is_refused",
        "test_inputs.py::test_a_pos_outside_start_positions_is_refused"],
    "10 bundled world names refused in --set, defaults, Gym": [
        "test_inputs.py::test_bundled_world_names_are_accepted_in_protocol_worlds",
        "test_envs.py::test_a_bundled_world_is_accepted_by_name"],
    "11 a read-only or occupied --out named by its temporary": [
        "test_output_folder.py::test_a_read_only_out_is_named_never_the_temporary",
        "test_output_folder.py::test_commands_writing_into_an_occupied_out_name_it",
        "test_output_folder.py::test_a_write_names_its_target_never_the_temporary"],
    "12 errors that name no field (1e300, --seed -1, dropped table, Gym)": [
        "test_inputs.py::test_a_world_number_no_maze_could_have_is_refused_naming_it",
        "test_inputs.py::test_world_config_numbers_are_bounded",
        "test_inputs.py::test_a_world_files_place_cells_must_be_a_regular_file",
        "test_output_folder.py::test_a_dropped_table_is_refused_by_name_and_not_recreated",
        "test_envs.py::test_misuse_of_reset_is_one_line_naming_the_argument"],
    "13 partial writes on a refusal": [
        "test_output_folder.py::test_a_damaged_export_leaves_no_out_folder",
        "test_animate.py::test_a_gif_a_killed_animate_left_half_written_goes_with_the_next_"
        "write"],
}
"""Issue 29's items -> the tests (file::function, under tests/) that hold their cases."""


class Outcomes:
    """A pytest plugin that keeps each test's outcome (a failure in setup counts)."""

    def __init__(self) -> None:
        self.by_node: dict[str, str] = {}

    def pytest_runtest_logreport(self, report: pytest.TestReport) -> None:
        if report.failed or report.when == "call" or report.skipped:
            if self.by_node.get(report.nodeid) in (None, "passed"):
                self.by_node[report.nodeid] = report.outcome


def main() -> int:
    os.chdir(ROOT)
    outcomes = Outcomes()
    ids = [f"tests/{case}" for cases in CASES.values() for case in cases]
    pytest.main([*ids, "-q", "-p", "no:cacheprovider", "--no-header"], plugins=[outcomes])
    total = failed = 0
    print()
    for item, cases in CASES.items():
        ran = {node: outcome for node, outcome in outcomes.by_node.items()
               if any(node == f"tests/{c}" or node.startswith(f"tests/{c}[") for c in cases)}
        bad = sum(outcome != "passed" for outcome in ran.values()) + (not ran)
        total, failed = total + len(ran), failed + bad
        print(f"{'ok  ' if not bad else 'FAIL'} item {item}: {len(ran)} cases, {bad} failed")
    print(f"{total} cases, {failed} failures")
    return 0 if failed == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
