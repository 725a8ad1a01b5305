"""Integrity of checkpoints and model files: bytes overwritten inside a tensor, or a NaN / inf weight, are refused
naming the file (and the tensor); a damaged training checkpoint is neither resumed nor silently replaced; files
written before they carried a hash still load; the hash leaves the files deterministic."""

from __future__ import annotations

import io
import struct
import zipfile
from pathlib import Path

import pytest
import torch

from rnr.config import LocalizerConfig, load_params
from rnr.data.store import load_split
from rnr.errors import DataError
from rnr.localization.net import LocalizationNet, load_localization_net, save_localizer
from rnr.model import RNRMapModel, Variant, load_model, save_model
from rnr.training.autoencoder import CHECKPOINT_SECTIONS, checkpoint_config, train_autoencoder
from rnr.training.checkpoint import load_checkpoint
from tests.reliability.tiny_project import make_project, run_stage, tiny_frames

CKPT = Path("checkpoints/autoencoder/true_true.ckpt")
MODEL = Path("models/autoencoder/true_true.pt")
VARIANT = Variant(True, True)
PARAMS = {"train_autoencoder": {"steps": 12, "checkpoint_every": 3}}


def tensor_entries(path: Path) -> list[tuple[int, int]]:
    """(offset in the file, size) of each tensor's bytes in a ``torch.save`` zip, largest first."""
    data = path.read_bytes()
    out = []
    with zipfile.ZipFile(path) as zf:
        for info in zf.infolist():
            if "/data/" in info.filename and info.filename.rsplit("/", 1)[1].isdigit():
                name_len, extra_len = struct.unpack("<HH", data[info.header_offset + 26:info.header_offset + 30])
                out.append((info.header_offset + 30 + name_len + extra_len, info.file_size))
    return sorted(out, key=lambda e: -e[1])


def overwrite_inside_a_tensor(path: Path, n: int = 64, byte: int = 0x7F) -> None:
    """Overwrite ``n`` bytes in the middle of the file's largest tensor (0x7f7f7f7f: float32 3.4e38, finite)."""
    offset, size = tensor_entries(path)[0]
    assert size >= n, f"{path}: largest tensor holds {size} bytes"
    data = bytearray(path.read_bytes())
    start = offset + (size - n) // 2
    assert data[start:start + n] != bytes([byte]) * n
    data[start:start + n] = bytes([byte]) * n
    path.write_bytes(bytes(data))


def tiny_model(cfg) -> RNRMapModel:
    torch.manual_seed(0)
    return RNRMapModel(cfg.model, VARIANT)


@pytest.fixture
def project(tmp_path) -> Path:
    return make_project(tmp_path / "project", {"train": [tiny_frames(11)]}, PARAMS)


def test_a_checkpoint_with_bytes_overwritten_in_a_tensor_is_refused_not_resumed(project, capsys):
    cfg = load_params(project / "params.yaml")
    scenes = load_split(project / "data/resized", "train")
    train_autoencoder(cfg, VARIANT, scenes, project / MODEL, project / CKPT, stop_after=6)
    assert torch.load(project / CKPT, weights_only=True)["step"] == 6 and not (project / MODEL).exists()
    overwrite_inside_a_tensor(project / CKPT)
    damaged = (project / CKPT).read_bytes()

    done = run_stage(project, "train_autoencoder", "true", "true")
    assert done.returncode == 2, done.stdout + done.stderr
    assert "resuming" not in done.stdout and "starting afresh" not in done.stdout
    assert str(CKPT) in done.stderr and "does not match its stored sha256" in done.stderr
    assert f"delete {CKPT} to train this run afresh" in done.stderr
    assert not (project / MODEL).exists()
    assert (project / CKPT).read_bytes() == damaged  # left as it was, for the user to look at or delete
    assert not Path(f"{project / CKPT}.lock").exists()

    # in-process the same: a DataError naming the file and the tensor
    capsys.readouterr()
    with pytest.raises(DataError, match=r"true_true\.ckpt: tensor (modules|optimizer)/\S+ does not match"):
        train_autoencoder(cfg, VARIANT, scenes, project / MODEL, project / CKPT)
    assert "resuming" not in capsys.readouterr().out and not (project / MODEL).exists()

    (project / CKPT).unlink()  # what the message says: then it trains afresh
    again = run_stage(project, "train_autoencoder", "true", "true")
    assert again.returncode == 0, again.stderr
    load_model(project / MODEL, cfg.model, VARIANT)


def test_a_non_finite_or_truncated_checkpoint_is_refused_and_another_configuration_starts_afresh(project, capsys):
    cfg = load_params(project / "params.yaml")
    scenes = load_split(project / "data/resized", "train")
    ckpt = project / CKPT
    train_autoencoder(cfg, VARIANT, scenes, project / MODEL, ckpt, stop_after=3)
    blob = torch.load(ckpt, weights_only=True)
    state = blob["modules"]["model"]
    key = next(k for k, v in state.items() if v.is_floating_point() and v.numel() > 1)

    nan = {**blob, "modules": {"model": {**state, key: state[key].clone().fill_(float("nan"))}}}
    nan.pop("integrity")  # an old-format file (no hash): still checked for finiteness
    torch.save(nan, ckpt)
    with pytest.raises(DataError, match=rf"true_true\.ckpt: tensor modules/model/{key} holds \d+ non-finite"):
        train_autoencoder(cfg, VARIANT, scenes, project / MODEL, ckpt)

    torch.save(blob, ckpt)
    ckpt.write_bytes(ckpt.read_bytes()[:-100])
    with pytest.raises(DataError, match=r"damaged checkpoint: .*true_true\.ckpt: not a readable checkpoint.*delete"):
        train_autoencoder(cfg, VARIANT, scenes, project / MODEL, ckpt)

    torch.save(blob, ckpt)  # intact, of another configuration: a param change, so afresh as before
    other = load_params(project / "params.yaml")
    other.train_autoencoder.lr = cfg.train_autoencoder.lr * 2
    capsys.readouterr()
    train_autoencoder(other, VARIANT, scenes, project / MODEL, ckpt, stop_after=1)
    assert "starting afresh" in (out := capsys.readouterr().out) and "train.lr" in out


def test_a_checkpoint_written_before_checkpoints_had_a_hash_resumes(project, capsys):
    cfg = load_params(project / "params.yaml")
    scenes = load_split(project / "data/resized", "train")
    full = train_autoencoder(cfg, VARIANT, scenes, project / "full.pt", project / "full.ckpt")
    train_autoencoder(cfg, VARIANT, scenes, project / MODEL, project / CKPT, stop_after=6)
    blob = torch.load(project / CKPT, weights_only=True)
    assert set(blob["integrity"]["tensors"]) >= {f"modules/model/{k}" for k in blob["modules"]["model"]}
    del blob["integrity"]
    torch.save(blob, project / CKPT)  # what the previous code wrote
    assert load_checkpoint(project / CKPT, checkpoint_config(cfg, VARIANT), CHECKPOINT_SECTIONS)["step"] == 6
    capsys.readouterr()
    resumed = train_autoencoder(cfg, VARIANT, scenes, project / MODEL, project / CKPT)
    assert "resuming from step 6" in capsys.readouterr().out
    assert resumed["history"] == full["history"]
    assert (project / MODEL).read_bytes() == (project / "full.pt").read_bytes()


def test_a_model_file_with_a_flipped_byte_is_refused_naming_the_file_and_tensor(tmp_path):
    cfg = load_params(make_project(tmp_path / "p", {"train": [tiny_frames(11)]}) / "params.yaml")
    path = tmp_path / "m.pt"
    save_model(path, tiny_model(cfg), VARIANT, cfg.model)
    load_model(path, cfg.model, VARIANT)
    offset, size = tensor_entries(path)[0]
    data = bytearray(path.read_bytes())
    data[offset + size // 2] ^= 0x01  # one bit of one weight
    path.write_bytes(bytes(data))
    with pytest.raises(DataError, match=r"m\.pt: tensor state/\S+ does not match its stored sha256"):
        load_model(path, cfg.model, VARIANT)


def test_a_model_with_an_inf_weight_is_refused(tmp_path):
    cfg = load_params(make_project(tmp_path / "p", {"train": [tiny_frames(11)]}) / "params.yaml")
    model = tiny_model(cfg)
    name, param = next((n, p) for n, p in model.named_parameters() if p.numel() > 1)
    with torch.no_grad():
        param.view(-1)[0] = float("inf")
    save_model(tmp_path / "inf.pt", model, VARIANT, cfg.model)  # its hash matches: the weights are what is bad
    with pytest.raises(DataError, match=rf"inf\.pt: tensor state/{name} holds 1 non-finite value \(NaN or inf\)"):
        load_model(tmp_path / "inf.pt", cfg.model, VARIANT)


def test_an_old_model_file_without_a_hash_loads_and_the_hash_is_deterministic(tmp_path):
    cfg = load_params(make_project(tmp_path / "p", {"train": [tiny_frames(11)]}) / "params.yaml")
    model = tiny_model(cfg)
    save_model(tmp_path / "a.pt", model, VARIANT, cfg.model)
    save_model(tmp_path / "b.pt", tiny_model(cfg), VARIANT, cfg.model)
    assert (tmp_path / "a.pt").read_bytes() == (tmp_path / "b.pt").read_bytes()  # same weights, same bytes
    blob = torch.load(tmp_path / "a.pt", weights_only=True)
    assert set(blob) == {"state", "variant", "model", "integrity"}
    assert set(blob["integrity"]["tensors"]) == {f"state/{k}" for k in model.state_dict()}

    buf = io.BytesIO()  # what the previous save_model wrote
    torch.save({"state": model.state_dict(), "variant": VARIANT.tag, "model": blob["model"]}, buf)
    (tmp_path / "old.pt").write_bytes(buf.getvalue())
    loaded = load_model(tmp_path / "old.pt", cfg.model, VARIANT)
    assert all(torch.equal(a, b) for a, b in zip(loaded.state_dict().values(), model.state_dict().values(),
                                                  strict=True))
    state = {k: v.clone() for k, v in model.state_dict().items()}
    key = next(k for k, v in state.items() if v.is_floating_point())
    state[key].view(-1)[-1] = float("nan")
    torch.save({"state": state, "variant": VARIANT.tag, "model": blob["model"]}, tmp_path / "old_nan.pt")
    with pytest.raises(DataError, match=rf"old_nan\.pt: tensor state/{key} holds 1 non-finite"):
        load_model(tmp_path / "old_nan.pt", cfg.model, VARIANT)


def test_a_localizer_file_is_checked_too(tmp_path):
    lc = LocalizerConfig(window=8, rotations=4, feature_dim=4, unet_width=4, unet_levels=1, head_width=4)
    torch.manual_seed(0)
    net = LocalizationNet(lc, 8, "weighted")
    path = tmp_path / "proposed.pt"
    save_localizer(path, net, "proposed", VARIANT, lc)
    first = path.read_bytes()
    save_localizer(path, net, "proposed", VARIANT, lc)
    assert path.read_bytes() == first
    assert load_localization_net(path, lc)[1]["method"] == "proposed"
    overwrite_inside_a_tensor(path)
    with pytest.raises(DataError, match=r"proposed\.pt: tensor state/\S+ does not match its stored sha256"):
        load_localization_net(path, lc)
    blob = torch.load(io.BytesIO(first), weights_only=True)
    blob["latent_dim"] = 9  # a header field changed: the hash covers it
    torch.save(blob, path)
    with pytest.raises(DataError, match=r"proposed\.pt: its fields other than tensors do not match"):
        load_localization_net(path, lc)
    del blob["integrity"]
    blob["latent_dim"] = 8
    next(v for v in blob["state"].values() if v.is_floating_point()).view(-1)[0] = float("-inf")
    torch.save(blob, path)
    with pytest.raises(DataError, match=r"proposed\.pt: tensor state/\S+ holds 1 non-finite"):
        load_localization_net(path, lc)
