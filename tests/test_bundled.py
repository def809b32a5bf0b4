"""The bundled configs, worlds and robot (pcnav.config.bundled): found by name, a file of the
same name wins, and their listing."""

from pathlib import Path

import pytest

from pcnav.cli.main import main
from pcnav.config import bundled, load_config
from pcnav.errors import PcnavError

REPO = Path(__file__).resolve().parents[1]


def test_the_bundled_folders_are_the_repositorys_in_an_editable_install():
    for kind in ("experiments", "worlds", "robots"):
        assert bundled.folder(kind).samefile(REPO / kind)
    assert {"table1", "table1_dynamic", "detours"} <= set(bundled.configs())
    assert {"M000", "M104", "M204"} <= set(bundled.worlds())


def test_a_name_finds_the_bundled_file_and_a_file_of_that_name_wins(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert bundled.config_file("table1") == bundled.configs()["table1"]
    assert bundled.config_file("table1.toml") == bundled.configs()["table1"]
    assert bundled.config_file("experiments/table1.toml") == bundled.configs()["table1"]
    assert bundled.world_file("worlds/M104.toml") == bundled.worlds()["M104"]
    assert bundled.world_file("M104.toml") == bundled.worlds()["M104"]
    assert bundled.world_file("M999") == Path("M999")  # neither: the caller says "no such file"
    (tmp_path / "table1").write_text("[protocol]\ntrials = 2\n")
    assert bundled.config_file("table1") == Path("table1")
    assert bundled.world_file("M104", tmp_path) == bundled.worlds()["M104"]
    (tmp_path / "M104").write_text("")
    assert bundled.world_file("M104", tmp_path) == tmp_path / "M104"


def test_a_config_may_name_bundled_worlds(tmp_path):
    (tmp_path / "mine.toml").write_text('[protocol]\nworlds = ["M104", "../nowhere.toml"]\n')
    cfg = load_config(tmp_path / "mine.toml")
    assert cfg.protocol.worlds == [str(bundled.worlds()["M104"].resolve()),
                                   str((tmp_path / "../nowhere.toml").resolve())]


def test_pcnav_list_shows_each_config_and_world_with_its_first_comment_line(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    for name, path in (*bundled.configs().items(), *bundled.worlds().items()):
        assert f"  {name}" in out and bundled.first_comment(path) in out


def test_a_missing_bundled_folder_is_one_line(monkeypatch):
    def missing(package):
        raise ModuleNotFoundError(package)

    monkeypatch.setattr(bundled, "files", missing)
    with pytest.raises(PcnavError, match="pcnav.robots: not installed"):
        bundled.urdf_path()
