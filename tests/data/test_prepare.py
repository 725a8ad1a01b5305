import dataclasses
import json
import shutil

import pytest

from rnr.config import ConfigError, from_dict
from rnr.data.prepare import prepare_data, read_split_list, select_scannet_scenes
from rnr.errors import DataError

SCENE = "scene_sun3d_studyroom"


def test_split_lists_ship_with_the_package():
    assert len(read_split_list("train")) == 1201
    test = read_split_list("test")
    assert len(test) == 100 and test[0] == "scene0707_00"


@pytest.fixture()
def fake_scannet_root(tmp_path, fixture_dir):
    """Five official test-scene names, each a link to the real fixture's export folder."""
    root = tmp_path / "scans"
    root.mkdir()
    for name in read_split_list("test")[:5]:
        (root / name).symlink_to(fixture_dir / "export" / SCENE, target_is_directory=True)
    return root


def test_scene_count_is_a_seeded_draw_from_the_split_list(fake_scannet_root):
    split = from_dict({"data": {"test": {"source": "scannet", "root": str(fake_scannet_root), "scenes": 3}}}).data.test
    first = select_scannet_scenes(split, seed=0, split_name="test")
    assert first == select_scannet_scenes(split, seed=0, split_name="test")
    assert len(first) == 3 and set(first) <= set(read_split_list("test")[:5])
    draws = {tuple(select_scannet_scenes(split, seed=s, split_name="test")) for s in range(6)}
    assert len(draws) > 1
    too_many = dataclasses.replace(split, scenes=6)
    with pytest.raises(DataError, match="asked for 6 scenes .* only 5"):
        select_scannet_scenes(too_many, seed=0, split_name="test")


def test_missing_scene_names_the_root(fixture_dir):
    split = from_dict({"data": {"test": {"source": "scannet", "root": str(fixture_dir / "export"),
                                         "scenes": [SCENE, "scene9999_00"]}}}).data.test
    with pytest.raises(DataError, match="scene9999_00 not found under"):
        select_scannet_scenes(split, seed=0, split_name="test")


def tiny_config(test_root, form_scenes=(SCENE,), **data):
    return from_dict({
        "data": {"train": {"scenes": 1},
                 "test": {"source": "scannet", "root": str(test_root), "scenes": list(form_scenes), "up": "auto"},
                 **data},
        "synthetic": {"frames_per_scene": 6, "width": 80, "height": 60, "fx": 72.2, "fy": 72.2,
                      "cx": 39.9, "cy": 30.3, "max_rooms": 1, "workers": 1},
    })


@pytest.mark.parametrize("form", ["export", "sens"])
def test_prepare_synthetic_train_and_real_test(tmp_path, fixture_dir, form):
    manifest = prepare_data(tiny_config(fixture_dir / form), tmp_path / "prepared")
    assert (tmp_path / "prepared" / "manifest.json").is_file()
    train = manifest["splits"]["train"]["scenes"]
    assert len(train) == 1 and (tmp_path / "prepared" / "train" / train[0]["name"] / "scene.json").is_file()
    (scene,) = manifest["splits"]["test"]["scenes"]
    assert scene["format"] == form and scene["num_frames"] == 50
    assert scene["dropped"] == {"invalid_pose": [17]} and len(scene["frames"]) == 49
    assert manifest["summary"]["test"] == {"scenes": 1, "frames_kept": 49, "frames_dropped": {"invalid_pose": 1}}
    assert manifest["summary"]["synthetic_frames"] == 6


def test_corrupt_frame_is_an_error_or_a_counted_skip(tmp_path, fixture_dir):
    root = tmp_path / "export"
    shutil.copytree(fixture_dir / "export" / SCENE, root / SCENE)
    for path in (root / SCENE).rglob("*"):
        path.chmod(0o644 if path.is_file() else 0o755)
    (root / SCENE / "depth" / "3.png").write_bytes(b"\x89PNG\r\n\x1a\n garbage")
    with pytest.raises(DataError, match=r"depth/3\.png"):
        prepare_data(tiny_config(root), tmp_path / "a")
    manifest = prepare_data(tiny_config(root, skip_bad_frames=True), tmp_path / "b")
    (scene,) = manifest["splits"]["test"]["scenes"]
    assert scene["dropped"] == {"invalid_pose": [17], "unreadable": [3]}
    assert manifest["summary"]["test"]["frames_dropped"] == {"invalid_pose": 1, "unreadable": 1}


def test_robot_camera_share_records_the_last_training_scenes_from_a_robot_mount(tmp_path):
    cfg = from_dict({
        "data": {"train": {"scenes": 3}, "test": {"scenes": 1}},
        "synthetic": {"frames_per_scene": 4, "width": 80, "height": 60, "fx": 72.2, "fy": 72.2,
                      "cx": 39.9, "cy": 30.3, "max_rooms": 1, "workers": 1,
                      "robot_camera_share": 0.5, "robot_camera_height_min": 0.4, "robot_camera_height_max": 0.5},
    })
    manifest = prepare_data(cfg, tmp_path / "prepared")
    train, test = manifest["splits"]["train"], manifest["splits"]["test"]
    assert train["robot_camera_scenes"] == ["synth_train_001", "synth_train_002"]  # round(1.5) halves up
    assert test["robot_camera_scenes"] == []

    def height(split, name, root="prepared"):
        scene = json.loads((tmp_path / root / split / name / "scene.json").read_text())
        return scene["metadata"]["camera_height"]

    assert 1.0 <= height("train", "synth_train_000") <= 1.7
    assert all(0.4 <= height("train", f"synth_train_00{i}") <= 0.5 for i in (1, 2))
    assert 1.0 <= height("test", "synth_test_000") <= 1.7
    # the hand-held scenes are the ones a run without robot scenes generates, seed for seed
    plain = prepare_data(dataclasses.replace(cfg, synthetic=dataclasses.replace(cfg.synthetic, robot_camera_share=0.0)),
                         tmp_path / "plain")
    assert plain["splits"]["train"]["robot_camera_scenes"] == []
    assert height("train", "synth_train_000") == height("train", "synth_train_000", root="plain")
    assert (tmp_path / "plain" / "train" / "synth_train_000" / "color" / "0.jpg").read_bytes() == \
        (tmp_path / "prepared" / "train" / "synth_train_000" / "color" / "0.jpg").read_bytes()


def test_robot_camera_heights_must_be_ordered():
    with pytest.raises(ConfigError, match="robot_camera_height_min exceeds"):
        from_dict({"synthetic": {"robot_camera_height_min": 0.6, "robot_camera_height_max": 0.5}})


def test_the_manifest_file_is_the_same_bytes_when_the_same_scenes_are_generated_again(tmp_path):
    """No wall time in the DVC output: a re-run must not change its hash (and re-run every later stage)."""
    cfg = from_dict({
        "data": {"train": {"scenes": 1}, "test": {"scenes": 1}},
        "synthetic": {"frames_per_scene": 3, "width": 80, "height": 60, "fx": 72.2, "fy": 72.2,
                      "cx": 39.9, "cy": 30.3, "max_rooms": 1, "workers": 1},
    })
    first = prepare_data(cfg, tmp_path / "a")
    prepare_data(cfg, tmp_path / "b")
    assert "seconds" in first["summary"] and "synthetic_frames_per_s" in first["summary"]
    written = (tmp_path / "a" / "manifest.json").read_text()
    assert "seconds" not in json.loads(written)["summary"]
    assert written.replace("/a/", "/b/") == (tmp_path / "b" / "manifest.json").read_text()


TINY_SYNTHETIC = {"frames_per_scene": 4, "width": 80, "height": 60, "fx": 72.2, "fy": 72.2, "cx": 39.9, "cy": 30.3,
                  "max_rooms": 1, "workers": 1}


@pytest.fixture()
def own_sequences(tmp_path):
    """A user's own ScanNet-layout folder: two recorded rooms (generated here; never the shared test fixtures)."""
    from rnr.data.synthetic import generate_scene

    cfg = from_dict({"synthetic": dict(TINY_SYNTHETIC, frames_per_scene=6)}).synthetic
    root = tmp_path / "own"
    for i, name in enumerate(("office_a", "office_b")):
        generate_scene(cfg, 900 + i, root / name)
    return root


def test_data_train_lists_several_sources_whose_scenes_make_one_training_split(tmp_path, own_sequences):
    from rnr.data.resize import resize_all

    mixed = from_dict({"data": {"train": [{"scenes": 1},
                                          {"source": "scannet", "root": str(own_sequences),
                                           "scenes": ["office_a", "office_b"], "up": "auto", "max_frames": 4}],
                                "test": {"scenes": 1}},
                       "synthetic": TINY_SYNTHETIC, "resize": {"workers": 1, "floor_range_m": 6.0}})
    assert [s.source for s in mixed.data.sources("train")] == ["synthetic", "scannet"]
    manifest = prepare_data(mixed, tmp_path / "mixed")
    train = manifest["splits"]["train"]
    assert train["source"] == "mixed" and [c["source"] for c in train["config"]] == ["synthetic", "scannet"]
    assert [(s["name"], s["source"], s["up"]) for s in train["scenes"]] == [
        ("synth_train_000", "synthetic", "z"), ("office_a", "scannet", "auto"), ("office_b", "scannet", "auto")]
    assert [len(s["frames"]) <= 4 for s in train["scenes"][1:]] == [True, True]  # the source's own max_frames
    assert manifest["summary"]["train"]["scenes"] == 3
    # the synthetic scene is the one a single-source run generates, byte for byte
    single = prepare_data(from_dict({"data": {"train": {"scenes": 1}, "test": {"scenes": 1}},
                                     "synthetic": TINY_SYNTHETIC}), tmp_path / "single")
    assert single["splits"]["train"]["source"] == "synthetic"
    jpg = "train/synth_train_000/color/0.jpg"
    assert (tmp_path / "mixed" / jpg).read_bytes() == (tmp_path / "single" / jpg).read_bytes()
    # resize honours each scene's own up axis: gravity estimated for the user's rooms only
    index = resize_all(mixed, manifest, tmp_path / "resized")
    modes = {s["name"]: s["gravity"]["mode"] for s in index["splits"]["train"]["scenes"]}
    assert modes == {"synth_train_000": "z", "office_a": "auto", "office_b": "auto"}
    assert (tmp_path / "resized" / "train" / "office_b.npz").is_file()


@pytest.mark.parametrize(("train", "message"), [
    ([], r"data.train: the list of training sources is empty"),
    ([{"scenes": 1}, {"scenes": 2}], r"data.train: more than one synthetic source"),
    ([{"scenes": 1}, {"source": "scannet", "scenes": ["a"]}], r"data.train\[1\].root must name a ScanNet folder"),
    ([{"source": "scannet", "root": "x", "scenes": ["a", "b"]}, {"source": "scannet", "root": "y", "scenes": ["b"]}],
     r"data.train: scene\(s\) b listed by more than one source"),
    ([{"scenes": 1}, {"source": "scannet", "root": "x", "scenes": [SCENE]}],
     rf"data.real: {SCENE} is also in data.train.scenes"),
    ([{"scenes": 1, "sceens": 2}], r"unknown key\(s\) data.train\[0\].sceens"),
])
def test_bad_training_source_lists_are_errors_naming_the_key(train, message):
    with pytest.raises(ConfigError, match=message):
        from_dict({"data": {"train": train}})


def test_a_scene_two_sources_both_give_is_an_error_naming_it(tmp_path, own_sequences):
    (own_sequences / "synth_train_000").symlink_to(own_sequences / "office_a", target_is_directory=True)
    own = {"source": "scannet", "root": str(own_sequences), "scenes": ["synth_train_000"]}
    cfg = from_dict({"data": {"train": [{"scenes": 1}, own],
                              "test": {"scenes": 1}}, "synthetic": TINY_SYNTHETIC})
    with pytest.raises(DataError, match="data.train: scene synth_train_000 comes from two sources"):
        prepare_data(cfg, tmp_path / "prepared")
