"""The ``eval_real`` stage (stages/eval_real.py) on a few frames of the SUN3D fixture with tiny untrained models:
its file passes the report's checks, its figures are written, a training scene or a wrong folder is refused, and
a scene without depth is an error naming it, or a counted skip with ``data.skip_bad_frames``."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest
import yaml

from rnr.config import ConfigError
from rnr.errors import DataError
from rnr.reporting.real_table import real_markdown, real_scene_metrics
from rnr.reporting.recon_table import VARIANT_ORDER
from stages.eval_real import main
from tests.conftest import REPO
from tests.real_scenes import SCENE, TINY, copy_scene, deep_update, save_tiny_models, tiny_config, write_manifest


@pytest.fixture(scope="module")
def models(tmp_path_factory, fixture_dir):
    folder = tmp_path_factory.mktemp("models")
    return save_tiny_models(tiny_config(fixture_dir / "export"), folder)


def outputs(folder):
    return {"out": folder / "real" / f"{SCENE}.json", "recon_figure": folder / "figures" / f"real_{SCENE}.png",
            "track_figure": folder / "figures" / f"real_{SCENE}_tracks.png"}


def run_main(cfg, root, models, folder, manifest=None):
    autoencoders, localizers = models
    manifest = manifest or write_manifest(folder / "manifest.json")
    return main(cfg, SCENE, root / SCENE, manifest, autoencoders, localizers, **outputs(folder))


def test_the_stage_writes_tables_one_and_two_of_the_real_scene_and_its_figures(fixture_dir, models, tmp_path):
    root = fixture_dir / "export"
    summary = run_main(tiny_config(root), root, models, tmp_path)
    files = outputs(tmp_path)
    data = json.loads(files["out"].read_text())
    checked = real_scene_metrics(data, files["out"])
    assert summary.startswith(f"{SCENE}: 8 frames; Full PSNR RNR-Map ") and "map_centre" in summary
    assert (data["frames"], data["source_frames"], data["map_frames"], data["full_stride"]) == (8, 50, 1, 2)
    assert data["dropped"] == {} and data["gravity"]["mode"] == "auto" and data["proposed"] == "true_true"
    oracle = checked["recon"]["oracle"]
    assert (oracle["full"]["frames"], oracle["full"]["stride"], oracle["seen"]["frames"]) == (4, 2, 1)
    for tag in VARIANT_ORDER:
        full = checked["recon"][tag]["full"]
        assert full["psnr_over_oracle"] == pytest.approx(full["psnr"] - checked["recon"]["oracle"]["full"]["psnr"],
                                                         abs=2e-4)
    for method in ("rnr_map", "rnr_map_pf", "rnr_map_pp", "rnr_map_pp_pf", "map_centre"):
        assert checked["localization"][method]["frames"] == 8
    assert checked["localization"]["map_centre"]["e_ori"] is None
    for figure in (files["recon_figure"], files["track_figure"]):
        assert figure.read_bytes()[:4] == b"\x89PNG" and figure.stat().st_size > 10_000


def test_a_real_scene_among_the_training_scenes_is_refused(fixture_dir, models, tmp_path):
    root = fixture_dir / "export"
    manifest = write_manifest(tmp_path / "manifest.json", "scannet", ("scene0000_00", SCENE))
    with pytest.raises(DataError, match=rf"data.real: {SCENE} is among the training scenes"):
        run_main(tiny_config(root), root, models, tmp_path, manifest)
    assert not outputs(tmp_path)["out"].exists()


def test_a_folder_other_than_data_reals_is_refused(fixture_dir, models, tmp_path):
    autoencoders, localizers = models
    cfg = tiny_config(fixture_dir / "export")
    with pytest.raises(ConfigError, match=r"--scene-dir .* is not data.real's"):
        main(cfg, SCENE, tmp_path / SCENE, write_manifest(tmp_path / "m.json"), autoencoders, localizers,
             **outputs(tmp_path))


def test_a_scene_without_depth_is_skipped_and_counted_with_skip_bad_frames(fixture_dir, models, tmp_path):
    root = copy_scene(fixture_dir / "export" / SCENE, tmp_path / "data", 4, depth=np.zeros_like)
    cfg = tiny_config(root, data={"skip_bad_frames": True})
    summary = run_main(cfg, root, models, tmp_path)
    files = outputs(tmp_path)
    data = json.loads(files["out"].read_text())
    assert data["scene"] == SCENE and "no valid frame (empty_depth: 4)" in data["skipped"]
    assert summary.startswith(f"{SCENE}: skipped (data.skip_bad_frames)")
    assert files["recon_figure"].is_file() and files["track_figure"].is_file()  # DVC's plots exist either way
    md = real_markdown({SCENE: real_scene_metrics(data, files["out"])}, [])
    assert md.startswith("0 of 1 real scene of `data.real` evaluated") and "1 skipped" in md


def test_without_skip_bad_frames_the_stage_exits_2_naming_the_scene_without_depth(fixture_dir, models, tmp_path):
    root = copy_scene(fixture_dir / "export" / SCENE, tmp_path / "data", 4, depth=np.zeros_like)
    params = deep_update(TINY, {"data": {"real": [{"root": str(root), "scene": SCENE}]}})
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(params))
    autoencoders, localizers = models
    files = outputs(tmp_path)
    args = [sys.executable, "-m", "stages.eval_real", SCENE, "--scene-dir", str(root / SCENE),
            "--manifest", str(write_manifest(tmp_path / "manifest.json")), "--autoencoders", str(autoencoders),
            "--localizers", str(localizers), "--out", str(files["out"]), "--recon-figure", str(files["recon_figure"]),
            "--track-figure", str(files["track_figure"])]
    result = subprocess.run(args, cwd=tmp_path, env=dict(os.environ, PYTHONPATH=str(REPO)), capture_output=True,
                            text=True, timeout=300)
    assert result.returncode == 2, result.stderr
    assert f"eval_real: error: data.real scene {SCENE} ({root / SCENE}): " in result.stderr
    assert "no valid frame (empty_depth: 4)" in result.stderr
    assert not files["out"].exists()
