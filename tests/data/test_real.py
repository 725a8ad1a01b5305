"""The real test scenes of ``data.real`` (rnr/data/real.py): read and resized as the pipeline's scenes are,
gravity estimated, a bad scene an error naming it, and no real scene among the training scenes."""

import numpy as np
import pytest

from rnr.config import ConfigError
from rnr.data.real import find_real_scene, load_real_scene, refuse_training_scenes, scene_folder
from rnr.errors import DataError
from tests.real_scenes import SCENE, copy_scene, tiny_config


@pytest.fixture(scope="module")
def export(fixture_dir):
    return fixture_dir / "export"


def test_a_real_scene_is_resized_to_focal_128_in_a_z_up_world_with_gravity_estimated(export):
    cfg = tiny_config(export, eval_real={"max_frames": 10})
    scene = load_real_scene(cfg.data.real[0], cfg)
    assert scene.K[0, 0] == scene.K[1, 1] == 128.0 and scene.rgb.shape[1:] == (103, 139, 3)
    assert len(scene) == 10 and scene.info["source_frames"] == 50  # evenly strided down to eval_real.max_frames
    gravity = scene.info["gravity"]
    assert gravity["mode"] == "auto" and gravity["up"][1] > 0.99  # SUN3D's world is y-up: found, not assumed
    heights = scene.poses[:, 2, 3]
    assert np.all((heights > 1.2) & (heights < 1.8))  # cameras 1.5 m above the floor at z = 0 after alignment
    assert list(scene.map_frames) == [0]  # round(0.1 x 10) = 1 uniformly sampled map frame


def test_every_frame_is_kept_without_a_cap_and_the_invalid_pose_is_dropped_and_counted(export):
    cfg = tiny_config(export, eval_real={"max_frames": 0})
    scene = load_real_scene(cfg.data.real[0], cfg)
    assert len(scene) == 49 and scene.info["dropped"] == {"invalid_pose": 1}  # frame 17's pose is -inf
    assert 17 not in scene.frame_ids.tolist()


def test_a_real_scene_without_valid_depth_is_an_error_naming_it(export, tmp_path):
    root = copy_scene(export / SCENE, tmp_path, 6, depth=np.zeros_like)
    cfg = tiny_config(root)
    with pytest.raises(DataError, match=rf"data.real scene {SCENE} \(.*{SCENE}\): .*no valid frame \(empty_depth: 6\)"):
        load_real_scene(cfg.data.real[0], cfg)


def test_a_real_scene_whose_floor_is_not_seen_is_an_error_naming_it(export, tmp_path):
    def top_third(depth):
        out = depth.copy()
        out[depth.shape[0] // 3:] = 0
        return out

    root = copy_scene(export / SCENE, tmp_path, 8, depth=top_third)
    cfg = tiny_config(root)
    with pytest.raises(DataError, match=rf"data.real scene {SCENE} .*estimate_floor: only 0 up-facing points"):
        load_real_scene(cfg.data.real[0], cfg)


def test_a_missing_scene_folder_is_an_error_naming_it(tmp_path):
    cfg = tiny_config(tmp_path, scene="nowhere")
    with pytest.raises(DataError, match=r"data.real scene nowhere .*found neither an export folder"):
        load_real_scene(cfg.data.real[0], cfg)


def test_a_real_scene_among_the_prepared_scannet_training_scenes_is_refused(export):
    cfg = tiny_config(export)
    manifest = {"splits": {"train": {"source": "scannet", "scenes": [{"name": "scene0000_00"}, {"name": SCENE}]}}}
    with pytest.raises(DataError, match=rf"data.real: {SCENE} is among the training scenes"):
        refuse_training_scenes(cfg, manifest)
    refuse_training_scenes(cfg, {"splits": {"train": {"source": "scannet", "scenes": [{"name": "scene0000_00"}]}}})
    refuse_training_scenes(cfg, {"splits": {"train": {"source": "synthetic", "scenes": [{"name": SCENE}]}}})


def test_the_scene_is_looked_up_by_name(export):
    cfg = tiny_config(export)
    assert scene_folder(find_real_scene(cfg, SCENE)) == export / SCENE
    with pytest.raises(ConfigError, match=rf"'other' is not a scene of data.real \({SCENE}\)"):
        find_real_scene(cfg, "other")
