"""Output files appear whole, with ordinary permissions, or not at all."""

import os
import stat

import pytest

from pcnav.files import atomic_path


def test_written_whole_with_ordinary_permissions(tmp_path):
    old = os.umask(0o022)
    try:
        with atomic_path(tmp_path / "table.csv") as tmp:
            assert tmp.parent == tmp_path and tmp.suffix == ".csv"
            tmp.write_text("a,b\n")
            assert not (tmp_path / "table.csv").exists()  # not until the block ends
    finally:
        os.umask(old)
    assert (tmp_path / "table.csv").read_text() == "a,b\n"
    assert stat.S_IMODE((tmp_path / "table.csv").stat().st_mode) == 0o644
    assert os.listdir(tmp_path) == ["table.csv"]


def test_a_failure_leaves_nothing_and_keeps_the_old_file(tmp_path):
    (tmp_path / "fig.png").write_text("old")
    with pytest.raises(RuntimeError), atomic_path(tmp_path / "fig.png") as tmp:
        tmp.write_text("half")
        raise RuntimeError("crash while writing")
    assert os.listdir(tmp_path) == ["fig.png"] and (tmp_path / "fig.png").read_text() == "old"
