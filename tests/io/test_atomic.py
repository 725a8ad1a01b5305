import json
import os

import pytest

from rnr.io.atomic import atomic_dir, atomic_open, atomic_write_json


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
