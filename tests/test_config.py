import dataclasses
import os
import shutil
import subprocess
import sys

import pytest
import yaml

from rnr.config import Config, ConfigError, apply_overlay, describe, from_dict, load_params, to_dict
from tests.conftest import REPO


def test_params_yaml_matches_the_dataclass_defaults():
    assert load_params(REPO / "params.yaml") == Config()


def test_every_field_has_a_doc():
    def walk(obj, prefix=""):
        for f in dataclasses.fields(obj):
            value = getattr(obj, f.name)
            assert f.metadata.get("doc"), f"{prefix}{f.name} has no doc"
            if dataclasses.is_dataclass(value):
                walk(value, f"{prefix}{f.name}.")

    walk(Config())


@pytest.mark.parametrize(
    "data, message",
    [
        ({"data": {"train": {"sceens": 3}}}, "data.train.sceens"),
        ({"resize": {"focal": "128"}}, "resize.focal: expected a number"),
        ({"weight": 1}, "weight: expected true or false"),
        ({"synthetic": {"frames_per_scene": 1}}, "synthetic.frames_per_scene: 1 is out of range"),
        ({"data": {"test": {"source": "kitti"}}}, "data.test.source: 'kitti' is not one of"),
        ({"data": {"test": {"scenes": ["a", 3]}}}, "data.test.scenes"),
        ({"data": {"test": {"source": "scannet", "scenes": ["scene0707_00"]}}}, "data.test.root must name"),
        ({"data": {"train": {"scenes": ["scene0000_00"]}}}, "needs source: scannet"),
        ({"synthetic": {"min_rooms": 4, "max_rooms": 2}}, "synthetic.min_rooms"),
        ({"model": {"encoder": {"pe_free_dim": 32}}}, "model.encoder.pe_free_dim (32) must be below"),
        ({"colour": True}, "unknown key(s) colour"),
        ({"resize": {"max_depth_m": float("nan")}}, "resize.max_depth_m: expected a finite number"),
        ({"navigation": {"robot": {"robot_height": 0.9}}},
         "obstacle_max_height (0.6) is below navigation.robot.robot_height"),
        ({"runtime": {"scene_cache": -1}}, "runtime.scene_cache: -1 is out of range"),
        ({"train_autoencoder": {"lr": 1e9}}, "train_autoencoder.lr: 1000000000.0 is out of range (must be <= 1)"),
        ({"train_localizer": {"lr": 2.0}}, "train_localizer.lr: 2.0 is out of range"),
        ({"train_seed": 10**20}, "train_seed: 100000000000000000000 is out of range"),
        ({"data_seed": 1e20}, "data_seed: expected an integer, got float"),
        ({"train_autoencoder": None}, "train_autoencoder: the section is empty (null)"),
        ({"navigation": {"planner": None}}, "navigation.planner: the section is empty (null)"),
    ],
)
def test_bad_params_name_the_key(data, message):
    with pytest.raises(ConfigError) as err:
        from_dict(data)
    assert message in str(err.value)


def test_partial_sections_merge_onto_defaults():
    cfg = from_dict({"data": {"test": {"scenes": 2}}, "resize": {"focal": 100}})
    assert cfg.data.test.scenes == 2 and cfg.data.test.split_list == "test"
    assert cfg.data.train.scenes == Config().data.train.scenes
    assert cfg.resize.focal == 100.0 and isinstance(cfg.resize.focal, float)


def test_scene_list_for_scannet():
    cfg = from_dict({"data": {"test": {"source": "scannet", "root": "x", "scenes": ["scene0707_00"], "up": "auto"}}})
    assert cfg.data.test.scenes == ["scene0707_00"] and cfg.data.test.up == "auto"


def test_load_params_names_the_file(tmp_path):
    bad = tmp_path / "params.yaml"
    bad.write_text("data_seed: 0\nresize:\n  focl: 3\n")
    with pytest.raises(ConfigError, match=r"params.yaml: .*resize.focl"):
        load_params(bad)
    bad.write_text("data_seed: [0\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_params(bad)


def test_apply_overlay_deep_merges_and_keeps_comments(tmp_path):
    params = tmp_path / "params.yaml"
    shutil.copy(REPO / "params.yaml", params)
    cfg = apply_overlay(REPO / "configs" / "smoke.yaml", params)
    text = params.read_text()
    assert "# Default profile" in text  # comments survive the round trip
    merged = yaml.safe_load(text)
    assert merged["data"]["train"]["scenes"] == 2 and merged["data"]["train"]["source"] == "synthetic"
    assert load_params(params) == cfg
    assert to_dict(cfg)["synthetic"]["width"] == 320


def test_apply_overlay_rejects_unknown_keys_and_leaves_params_untouched(tmp_path):
    params = tmp_path / "params.yaml"
    shutil.copy(REPO / "params.yaml", params)
    before = params.read_text()
    overlay = tmp_path / "bad.yaml"
    overlay.write_text("synthetic:\n  frames: 3\n")
    with pytest.raises(ConfigError, match=r"bad.yaml .*synthetic.frames"):
        apply_overlay(overlay, params)
    assert params.read_text() == before


@pytest.mark.parametrize("overlay", ["smoke.yaml", "paper.yaml"])
def test_shipped_overlays_are_valid(tmp_path, overlay):
    params = tmp_path / "params.yaml"
    shutil.copy(REPO / "params.yaml", params)
    apply_overlay(REPO / "configs" / overlay, params)


def test_loaded_params_are_plain_python_values_that_weights_only_checkpoints_accept(tmp_path):
    """ruamel reads ``seed: 0`` as a ScalarInt and strings as ScalarStrings; in a checkpoint header they made
    ``torch.load(weights_only=True)`` fail, so a killed training run started afresh instead of resuming."""
    import torch

    from rnr.training.checkpoint import load_checkpoint, save_checkpoint
    from rnr.training.localizer import checkpoint_config

    cfg = load_params(REPO / "params.yaml")

    def leaves(node):
        if isinstance(node, dict):
            for v in node.values():
                yield from leaves(v)
        elif isinstance(node, (list, tuple)):
            for v in node:
                yield from leaves(v)
        else:
            yield node

    assert {type(v).__module__ for v in leaves(to_dict(cfg))} == {"builtins"}
    header = checkpoint_config(cfg, "proposed")
    net = torch.nn.Linear(2, 2)
    save_checkpoint(tmp_path / "c.ckpt", 3, {"net": net}, torch.optim.Adam(net.parameters()), [], header)
    assert load_checkpoint(tmp_path / "c.ckpt", header)["step"] == 3


def test_show_lists_the_params_file_values_and_survives_a_closed_pipe(tmp_path):
    params = tmp_path / "params.yaml"
    params.write_text("train_seed: 7\neval_localization:\n  success_m: 0.25\n")
    env = dict(os.environ, PYTHONPATH=str(REPO))
    out = subprocess.run([sys.executable, "-m", "rnr.config", "show", "--params", str(params)], env=env,
                         capture_output=True, text=True, check=True).stdout
    assert "train_seed = 7  #" in out and "eval_localization.success_m = 0.25  #" in out
    defaults = subprocess.run([sys.executable, "-m", "rnr.config", "show", "--defaults"], env=env,
                              capture_output=True, text=True, check=True).stdout
    assert "train_seed = 0  #" in defaults
    piped = subprocess.run(f"'{sys.executable}' -m rnr.config show --params '{params}' | head -1", shell=True,
                           env=env, capture_output=True, text=True)
    assert piped.returncode == 0 and piped.stdout.startswith("data_seed = 0") and "Traceback" not in piped.stderr


def test_the_old_seed_and_localization_keys_are_unknown_keys_naming_their_replacements(tmp_path):
    for text, key in (("seed: 0\n", "seed"), ("localization:\n  steps: 3\n", "localization")):
        (tmp_path / "params.yaml").write_text(text)
        with pytest.raises(ConfigError, match=rf"unknown key\(s\) {key}; known keys here: data_seed, train_seed"):
            load_params(tmp_path / "params.yaml")


REAL = {"root": "../shared/fixtures/scannet_sun3d_studyroom/export", "scene": "scene_sun3d_studyroom"}


@pytest.mark.parametrize("data, message", [
    ({"data": {"real": [dict(REAL, upp="auto")]}}, "unknown key(s) data.real[0].upp; known keys here: root, scene, up"),
    ({"data": {"real": [dict(REAL, up="y")]}}, "data.real[0].up: 'y' is not one of ['auto', 'z']"),
    ({"data": {"real": ["../shared/fixtures/x"]}}, "data.real[0]: expected a mapping, got str"),
    ({"data": {"real": []}}, "data.real: list at least one real RGB-D scene"),
    ({"data": {"real": [{"root": "r"}]}}, "data.real[0]: both root and scene must be given"),
    ({"data": {"real": [REAL, dict(REAL, root="elsewhere")]}}, "scene_sun3d_studyroom listed more than once"),
    ({"data": {"real": [REAL], "train": {"source": "scannet", "root": "data/scannet",
                                         "scenes": ["scene0000_00", "scene_sun3d_studyroom"]}}},
     "data.real: scene_sun3d_studyroom is also in data.train.scenes; a real scene is a test scene only"),
    ({"eval_real": {"full_frames": 0}}, "eval_real.full_frames: 0 is out of range"),
    ({"eval_real": {"cap": 3}}, "unknown key(s) eval_real.cap"),
])
def test_bad_real_scenes_name_the_key(data, message):
    with pytest.raises(ConfigError) as err:
        from_dict(data)
    assert message in str(err.value)


def test_the_real_scenes_default_to_the_shared_fixtures_with_gravity_estimated_and_every_key_documented():
    cfg = Config()
    assert [(r.root, r.scene, r.up) for r in cfg.data.real] == [
        ("../shared/fixtures/scannet_sun3d_studyroom/export", "scene_sun3d_studyroom", "auto"),
        ("../shared/fixtures/hololens_office/export", "hololens_office", "auto")]
    assert all(f.metadata.get("doc") for f in dataclasses.fields(cfg.data.real[0]))
    lines = describe()
    assert any(line.startswith("data.real[1].up = 'auto'  # world up axis") for line in lines)
    assert from_dict({"data": {"real": [dict(REAL, up="z")]}}).data.real[0].up == "z"
