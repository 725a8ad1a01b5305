import numpy as np
import pytest

from rnr.data.store import LazyScenes, SceneFrames, load_scene, save_scene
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


def test_lazy_scenes_read_on_demand_and_keep_only_their_cache(tmp_path):
    paths = []
    for i in range(4):
        scene = make_scene(i + 2)
        scene.name = f"s{i}"
        paths.append(tmp_path / f"s{i}.npz")
        save_scene(paths[-1], scene)
    lazy = LazyScenes(paths, cache=2)
    assert len(lazy) == 4 and lazy.loads == 0  # nothing read yet
    assert [lazy[i].name for i in (0, 1, 0, 2, 0, 3, -1)] == ["s0", "s1", "s0", "s2", "s0", "s3", "s3"]
    # reads: s0, s1, s2 (drops s1), s3 (drops s2); s0 stays cached as the most recently used
    assert lazy.loads == 4 and sorted(lazy._loaded) == [0, 3]
    assert len(lazy[1]) == 3 and lazy.loads == 5  # s1 was dropped: read again
    np.testing.assert_array_equal(lazy[2].rgb, load_scene(paths[2]).rgb)
    with pytest.raises(IndexError):
        lazy[4]
    with pytest.raises(DataError, match="gone.npz: no such scene file"):
        LazyScenes([*paths, tmp_path / "gone.npz"], cache=2)
    with pytest.raises(ValueError, match="cache"):
        LazyScenes(paths, cache=0)


def test_load_split_lazily_gives_the_same_scenes(tmp_path):
    import json

    from rnr.data.store import load_split

    (tmp_path / "train").mkdir()
    files = []
    for i in range(3):
        save_scene(tmp_path / "train" / f"s{i}.npz", make_scene(i + 2))
        files.append({"file": f"s{i}.npz"})
    (tmp_path / "index.json").write_text(json.dumps({"splits": {"train": {"scenes": files}}}))
    eager, lazy = load_split(tmp_path, "train"), load_split(tmp_path, "train", cache=1)
    assert isinstance(eager, list) and isinstance(lazy, LazyScenes) and len(eager) == len(lazy) == 3
    for a, b in zip(eager, [lazy[i] for i in range(3)], strict=True):
        np.testing.assert_array_equal(a.depth, b.depth)
