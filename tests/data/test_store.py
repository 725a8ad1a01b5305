import numpy as np
import pytest

from rnr.data.store import SceneFrames, load_scene, save_scene
from rnr.errors import DataError


def make_scene(n=3):
    rng = np.random.default_rng(0)
    return SceneFrames(
        name="s", rgb=rng.integers(0, 255, (n, 4, 5, 3), dtype=np.uint8),
        depth=rng.integers(0, 5000, (n, 4, 5), dtype=np.uint16), poses=np.tile(np.eye(4), (n, 1, 1)),
        K=np.eye(3), frame_ids=np.arange(n), map_frames=np.array([0]), T_align=np.eye(4), info={"k": [1, 2]},
    )


def test_round_trip(tmp_path):
    scene = make_scene()
    save_scene(tmp_path / "s.npz", scene)
    back = load_scene(tmp_path / "s.npz")
    assert back.name == "s" and back.info == {"k": [1, 2]}
    for key in ("rgb", "depth", "poses", "K", "frame_ids", "map_frames", "T_align"):
        np.testing.assert_array_equal(getattr(back, key), getattr(scene, key))
    assert back.depth_m.dtype == np.float32 and back.depth_m.max() < 5.0


def test_damaged_or_missing_files_are_clear_errors(tmp_path):
    path = tmp_path / "s.npz"
    save_scene(path, make_scene())
    path.write_bytes(path.read_bytes()[:100])
    with pytest.raises(DataError, match="s.npz: not a readable resized scene"):
        load_scene(path)
    with pytest.raises(DataError, match="no such scene file"):
        load_scene(tmp_path / "missing.npz")
    np.savez(tmp_path / "pickled.npz", meta=np.array([{"a": 1}], dtype=object))
    with pytest.raises(DataError, match="pickled.npz"):
        load_scene(tmp_path / "pickled.npz")
