import json
import os
import stat

import pytest

from rnr.io.atomic import (
    atomic_dir,
    atomic_open,
    atomic_write_bytes,
    atomic_write_json,
    atomic_write_text,
    current_umask,
)


def test_failed_write_leaves_the_old_file_and_no_temp(tmp_path):
    target = tmp_path / "out.json"
    atomic_write_json(target, {"a": 1})
    with pytest.raises(RuntimeError), atomic_open(target) as fh:
        fh.write(b"half a fi")
        raise RuntimeError("killed mid-write")
    assert json.loads(target.read_text()) == {"a": 1}
    assert os.listdir(tmp_path) == ["out.json"]


def test_atomic_dir_replaces_whole_or_not_at_all(tmp_path):
    target = tmp_path / "scenes"
    with atomic_dir(target) as d:
        (d / "a.txt").write_text("1")
    with pytest.raises(KeyError), atomic_dir(target) as d:
        (d / "b.txt").write_text("2")
        raise KeyError("stopped")
    assert sorted(p.name for p in target.iterdir()) == ["a.txt"]
    with atomic_dir(target) as d:
        (d / "c.txt").write_text("3")
    assert sorted(p.name for p in target.iterdir()) == ["c.txt"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scenes"]


@pytest.fixture
def umask():
    """Set the process umask for a test; the old one comes back afterwards."""
    old = os.umask(0o022)
    os.umask(old)
    yield os.umask
    os.umask(old)


@pytest.mark.parametrize("mask", [0o022, 0o077, 0o002])
def test_the_final_file_has_the_mode_a_plain_open_gives(tmp_path, umask, mask):
    umask(mask)
    atomic_write_json(tmp_path / "out.json", {"a": 1})
    with open(tmp_path / "plain.json", "w") as fh:
        fh.write("{}")
    mode = stat.S_IMODE((tmp_path / "out.json").stat().st_mode)
    assert mode == 0o666 & ~mask == stat.S_IMODE((tmp_path / "plain.json").stat().st_mode)
    atomic_write_text(tmp_path / "out.json", "again")  # rewriting an existing file: the same rule
    assert stat.S_IMODE((tmp_path / "out.json").stat().st_mode) == 0o666 & ~mask
    with atomic_dir(tmp_path / "d") as d:
        (d / "x").write_text("1")
    assert stat.S_IMODE((tmp_path / "d").stat().st_mode) == 0o777 & ~mask


def test_current_umask_reads_without_changing_it(umask):
    umask(0o027)
    assert current_umask() == 0o027
    assert os.umask(0o027) == 0o027


@pytest.mark.parametrize("error", [RuntimeError, KeyboardInterrupt, SystemExit])
def test_any_failure_removes_the_temp_file_and_keeps_the_old_file(tmp_path, error):
    target = tmp_path / "out.bin"
    atomic_write_bytes(target, b"old content")
    with pytest.raises(error), atomic_open(target) as fh:
        fh.write(b"new, half")
        raise error("stopped")
    assert target.read_bytes() == b"old content"
    assert os.listdir(tmp_path) == ["out.bin"]
    with pytest.raises(error), atomic_dir(tmp_path / "d") as d:
        (d / "x").write_text("1")
        raise error("stopped")
    assert os.listdir(tmp_path) == ["out.bin"]


def test_a_failed_first_write_leaves_nothing(tmp_path):
    with pytest.raises(TypeError):
        atomic_write_json(tmp_path / "new.json", {"a": object()})  # not JSON: fails before the file is opened
    with pytest.raises(TypeError), atomic_open(tmp_path / "new.bin") as fh:
        fh.write("text into a binary file")
    assert os.listdir(tmp_path) == []


def test_a_failed_rename_removes_the_temp_file(tmp_path, monkeypatch):
    target = tmp_path / "out.txt"
    atomic_write_text(target, "old")

    def refuse(src, dst):
        raise OSError("no rename today")

    monkeypatch.setattr(os, "replace", refuse)
    with pytest.raises(OSError, match="no rename today"):
        atomic_write_text(target, "new")
    assert target.read_text() == "old" and os.listdir(tmp_path) == ["out.txt"]
