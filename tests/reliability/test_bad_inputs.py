"""Bad input catalogue: each bad file gives a DataError / ConfigError naming the file, frame or key, or
(with ``data.skip_bad_frames``) a counted skip -- never a bare traceback from numpy, cv2 or torch.

Already covered elsewhere (not repeated here): corrupt / truncated JPEG and PNG through the export
reader and corrupt .sens payloads (tests/data/test_scannet.py), a truncated .sens
(``test_truncated_fixture_sens``), a corrupt depth PNG skipped and counted
(tests/data/test_prepare.py), unknown keys / wrong types / out-of-range params (tests/test_config.py),
``GlobalMap.from_dict`` of another configuration (tests/mapping/test_mapping_fusion.py), a model
file of another variant or configuration (tests/training/test_autoencoder.py).
"""

import io
import shutil
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch

from rnr.config import EncoderConfig, MapConfig, ResizeConfig, from_dict
from rnr.data.prepare import check_frames, scene_entry
from rnr.data.resize import resize_scene
from rnr.data.scannet import ExportReader
from rnr.data.store import save_scene
from rnr.errors import DataError
from rnr.mapping import GlobalMap, MapEncoder, MapGrid, register_frames
from rnr.mapping.fusion import MapConfigError, load_map
from rnr.model import RNRMapModel, Variant, load_model, save_model
from rnr.training.autoencoder import checkpoint_config
from rnr.training.checkpoint import load_checkpoint, save_checkpoint
from tests.reliability.tiny_project import TINY_PARAMS, make_project, run_stage, tiny_frames

SCENE = "scene_sun3d_studyroom"


@pytest.fixture()
def export(tmp_path, fixture_dir) -> Path:
    """A writable copy of the real fixture's export folder (50 frames; frame 17 has a -inf pose)."""
    root = tmp_path / "export"
    shutil.copytree(fixture_dir / "export" / SCENE, root / SCENE)
    for path in (root / SCENE).rglob("*"):
        path.chmod(0o644 if path.is_file() else 0o755)
    return root / SCENE


def _jpeg(width: int, height: int) -> bytes:
    ok, buf = cv2.imencode(".jpg", np.full((height, width, 3), 128, np.uint8))
    assert ok
    return buf.tobytes()


def test_corrupt_or_wrong_size_colour_is_a_counted_skip_or_a_clear_error(export):
    jpg = (export / "color" / "4.jpg").read_bytes()
    (export / "color" / "4.jpg").write_bytes(jpg[: len(jpg) // 3])  # truncated
    (export / "color" / "6.jpg").write_bytes(_jpeg(640, 480))  # decodes, but not the scene's size
    kept, dropped = check_frames(ExportReader(export), 0, skip_bad=True)
    assert dropped["unreadable"] == [4, 6] and dropped["invalid_pose"] == [17] and len(kept) == 47
    # without skip_bad_frames the manifest keeps them and the resize stage stops, naming file and frame
    entry = scene_entry(ExportReader(export), export.parent, 0, skip_bad=False)
    assert 4 in entry["frames"]
    for frame, message in ((4, r"color/4\.jpg \(frame 4\): JPEG is truncated"),
                           (6, r"color/6\.jpg \(frame 6\): JPEG is 640x480, expected 1296x968")):
        with pytest.raises(DataError, match=message):
            resize_scene({**entry, "frames": [0, frame]}, "z", ResizeConfig(), export.parent / "out.npz")


def test_nan_inf_and_non_rigid_poses_are_dropped_and_counted(export):
    (export / "pose" / "3.txt").write_text("nan nan nan nan\nnan nan nan nan\nnan nan nan nan\nnan nan nan nan\n")
    (export / "pose" / "5.txt").write_text("1 0 0 0\n0 1 0 nan\n0 0 1 0\n0 0 0 1\n")
    (export / "pose" / "8.txt").write_text("-inf -inf -inf -inf\n" * 4)
    (export / "pose" / "9.txt").write_text("2 0 0 0\n0 2 0 0\n0 0 2 0\n0 0 0 1\n")  # a scale, not a rotation
    entry = scene_entry(ExportReader(export), export.parent, 0, skip_bad=False)
    assert entry["dropped"] == {"invalid_pose": [3, 5, 8, 9, 17]} and len(entry["frames"]) == 45


def test_all_zero_depth_is_dropped_and_counted_and_a_scene_without_frames_is_an_error(export):
    cv2.imwrite(str(export / "depth" / "9.png"), np.zeros((480, 640), np.uint16))
    kept, dropped = check_frames(ExportReader(export), 0, skip_bad=False)
    assert dropped["empty_depth"] == [9] and 9 not in kept
    for i in ExportReader(export).frame_ids:
        cv2.imwrite(str(export / "depth" / f"{i}.png"), np.zeros((480, 640), np.uint16))
    with pytest.raises(DataError, match=rf"scene {SCENE} .*no valid frame \(invalid_pose: 1, empty_depth: 49\)"):
        scene_entry(ExportReader(export), export.parent, 0, skip_bad=False)


def test_nan_and_zero_depth_pixels_register_nothing():
    """Depth stored by the readers is uint16 (no NaN); depth handed to F_reg as float may be NaN:
    those pixels count as no depth, exactly like 0."""
    cfg = MapConfig(size=16, cell_size=0.25)
    torch.manual_seed(0)
    encoder = MapEncoder(EncoderConfig(latent_dim=4, width=4, pe_bands=1), weight=True, pe=True)
    grid = MapGrid(origin_xy=(-2.0, -2.0), size=16, cell_size=0.25)
    K = torch.tensor([[8.0, 0, 7.5], [0, 8.0, 5.5], [0, 0, 1]])
    T = torch.tensor([[0.0, 0, 1, 0], [-1, 0, 0, 0], [0, -1, 0, 1.2], [0, 0, 0, 1]])[None]  # level, looking +x
    rgb = torch.rand(1, 3, 12, 16)
    depth = torch.full((1, 12, 16), 1.5)
    depth[:, :, :8] = float("nan")
    zeroed = depth.nan_to_num(0.0)
    with torch.no_grad():
        a = register_frames(encoder, rgb, depth, K, T, grid, cfg)
        b = register_frames(encoder, rgb, zeroed, K, T, grid, cfg)
        empty = register_frames(encoder, rgb, torch.full((1, 12, 16), float("nan")), K, T, grid, cfg)
    assert int(a.count) == int(b.count) > 0
    torch.testing.assert_close(a.S, b.S)
    torch.testing.assert_close(a.N, b.N)
    assert int(empty.count) == 0 and not empty.S.any() and torch.isfinite(empty.S).all()


def test_checkpoint_of_another_configuration_or_damaged_names_the_file_and_keys(tmp_path):
    cfg = from_dict(TINY_PARAMS)
    variant = Variant(True, True)
    model = RNRMapModel(cfg.model, variant)
    optimizer = torch.optim.Adam(model.parameters())
    path = tmp_path / "a.ckpt"
    save_checkpoint(path, 3, {"model": model}, optimizer, [], checkpoint_config(cfg, variant))
    other = from_dict({**TINY_PARAMS, "model": {**TINY_PARAMS["model"], "map": {"size": 64}},
                       "train_autoencoder": {**TINY_PARAMS["train_autoencoder"], "lr": 5e-4}})
    with pytest.raises(DataError, match=r"a\.ckpt: made with a different configuration "
                                        r"\(differs in: model\.map\.size, train\.lr\)"):
        load_checkpoint(path, checkpoint_config(other, variant))
    with pytest.raises(DataError, match=r"differs in: variant"):
        load_checkpoint(path, checkpoint_config(cfg, Variant(False, True)))
    data = path.read_bytes()
    for name, payload in (("cut.ckpt", data[: len(data) // 2]), ("noise.ckpt", b"\x00garbage" * 50)):
        (tmp_path / name).write_bytes(payload)
        with pytest.raises(DataError, match=rf"{name}: not a readable checkpoint"):
            load_checkpoint(tmp_path / name, checkpoint_config(cfg, variant))
    torch.save({"weights": torch.zeros(2)}, tmp_path / "foreign.ckpt")
    with pytest.raises(DataError, match=r"foreign\.ckpt: not a checkpoint of this project"):
        load_checkpoint(tmp_path / "foreign.ckpt", checkpoint_config(cfg, variant))
    save_model(tmp_path / "m.pt", model, variant, cfg.model)
    (tmp_path / "m.pt").write_bytes((tmp_path / "m.pt").read_bytes()[:300])
    with pytest.raises(DataError, match=r"m\.pt: not a readable model"):
        load_model(tmp_path / "m.pt", cfg.model, variant)


def test_map_file_of_another_configuration_or_damaged_names_the_file_and_keys(tmp_path):
    cfg = MapConfig(size=16)
    gmap = GlobalMap.empty(MapGrid((0.0, 0.0), 16, cfg.cell_size), cfg, 8, weight=True, pe=False)
    buf = io.BytesIO()
    torch.save(gmap.to_dict(), buf)
    path = tmp_path / "scene.pt"
    path.write_bytes(buf.getvalue())
    assert load_map(path, cfg, 8, weight=True, pe=False).S.shape == (8, 16, 16)
    with pytest.raises(MapConfigError, match=r"scene\.pt: .*latent_dim: saved 8, expected 16; pe: saved False, "
                                             r"expected True; size: saved 16, expected 32"):
        load_map(path, MapConfig(size=32), 16, weight=True, pe=True)
    assert issubclass(MapConfigError, DataError)  # stages report it as one line (run_stage catches DataError)
    (tmp_path / "cut.pt").write_bytes(buf.getvalue()[:200])
    with pytest.raises(DataError, match=r"cut\.pt: not a readable map"):
        load_map(tmp_path / "cut.pt", cfg, 8, weight=True, pe=False)
    torch.save({"S": torch.zeros(1)}, tmp_path / "foreign.pt")
    with pytest.raises(DataError, match=r"foreign\.pt: not a map of this project \(no format_version, origin_xy, N\)"):
        load_map(tmp_path / "foreign.pt", cfg, 8, weight=True, pe=False)
    with pytest.raises(DataError, match=r"missing\.pt: no such map"):
        load_map(tmp_path / "missing.pt", cfg, 8, weight=True, pe=False)


def test_stage_reports_bad_input_in_one_line_and_exits_2(tmp_path):
    scene = tiny_frames(11)
    bad_params = make_project(tmp_path / "params", {"train": [scene]}, {"train_autoencoder": {"stepz": 3}})
    bad_scene = make_project(tmp_path / "scene", {"train": [scene]})
    npz = bad_scene / "data/resized/train" / f"{scene.name}.npz"
    save_scene(npz, scene)
    npz.write_bytes(npz.read_bytes()[:1000])
    for project, message in ((bad_params, "unknown key(s) train_autoencoder.stepz"),
                             (bad_scene, f"{scene.name}.npz: not a readable resized scene")):
        result = run_stage(project, "train_autoencoder", "true", "true")
        lines = result.stderr.strip().splitlines()
        assert result.returncode == 2, result.stderr
        assert len(lines) == 1 and lines[0].startswith("train_autoencoder: error: ") and message in lines[0], lines
        assert "Traceback" not in result.stderr + result.stdout
