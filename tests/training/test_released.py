"""Released autoencoder weights: a long run across sessions, its provenance, and the stage that installs it."""

import json

import pytest
import torch

from rnr.config import ConfigError, from_dict, to_dict
from rnr.data.store import save_scene
from rnr.errors import DataError
from rnr.model import Variant, load_model
from rnr.training.autoencoder import train_autoencoder
from rnr.training.checkpoint import resumable_checkpoint
from rnr.training.released import (
    install_release,
    read_release,
    release_paths,
    sessions_path,
    split_sha256,
    train_release,
)
from stages.train_autoencoder import main as train_stage
from tests.conftest import tiny_room
from tests.training.test_autoencoder import TINY

VARIANT = Variant(weight=True, pe=True)


def write_resized(root, seed: int = 11):
    """A resized directory (``index.json`` and ``train/``) with one tiny training scene."""
    (root / "train").mkdir(parents=True)
    save_scene(root / "train" / "tiny_000.npz", tiny_room(12, 0.25, seed=seed))
    index = {"splits": {"train": {"scenes": [{"name": "tiny_000", "file": "tiny_000.npz"}]}}}
    (root / "index.json").write_text(json.dumps(index))
    return root


@pytest.fixture(scope="module")
def resized(tmp_path_factory):
    return write_resized(tmp_path_factory.mktemp("resized"))


@pytest.fixture(scope="module")
def release(resized, tmp_path_factory):
    """A release trained in two sessions (5 steps, then the remaining 3), and the one-session run beside it."""
    work = tmp_path_factory.mktemp("release")
    cfg = from_dict(TINY)
    ckpt = work / "ckpt" / "true_true.ckpt"
    first = train_release(cfg, VARIANT, resized, ckpt, work / "out", "tests/TINY", steps_now=5)
    second = train_release(cfg, VARIANT, resized, ckpt, work / "out", "tests/TINY", steps_now=5)
    one_go = train_autoencoder(cfg, VARIANT, [tiny_room(12, 0.25)], work / "one.pt", work / "one.ckpt")
    return {"cfg": cfg, "dir": work / "out", "ckpt": ckpt, "first": first, "second": second, "one_go": one_go,
            "one_go_model": work / "one.pt"}


def test_a_long_run_resumes_across_sessions_and_releases_the_same_weights(release):
    assert release["first"] == {"step": 5, "steps": 8, "released": False}
    assert release["second"] == {"step": 8, "steps": 8, "released": True}
    pt, meta = release_paths(release["dir"], VARIANT)
    record = json.loads(meta.read_text())
    assert record["steps"] == 8 and record["summary"]["sessions"] == 2 and record["profile"] == "tests/TINY"
    sessions = json.loads(sessions_path(release["ckpt"]).read_text())
    assert [(s["from_step"], s["to_step"]) for s in sessions] == [(0, 5), (5, 8)]
    assert record["seconds"] == pytest.approx(sum(s["seconds"] for s in sessions), abs=0.11)
    for key in ("commit", "created", "model_sha256", "train_seed"):
        assert record[key] not in (None, "")
    assert record["params"]["model"] == to_dict(release["cfg"].model)
    assert "init" not in record["params"]["train_autoencoder"]
    # the same weights as one uninterrupted run, and the recorded loss history is that run's
    a = torch.load(pt, weights_only=True)["state"]
    b = torch.load(release["one_go_model"], weights_only=True)["state"]
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert [h["loss"] for h in record["history"]] == pytest.approx([h["loss"] for h in release["one_go"]["history"]])


def test_the_stage_installs_a_release_without_training(release, resized, tmp_path):
    cfg = from_dict({**TINY, "train_autoencoder": {**TINY["train_autoencoder"], "init": "released"}})
    out = {"model": tmp_path / "m.pt", "checkpoint": tmp_path / "c.ckpt", "metrics": tmp_path / "m.json",
           "figure": tmp_path / "loss.png"}
    text = train_stage(cfg, True, True, resized, release["dir"], **out)
    assert "released weights installed" in text and "8 steps" in text
    pt, _ = release_paths(release["dir"], VARIANT)
    assert out["model"].read_bytes() == pt.read_bytes()
    load_model(out["model"], cfg.model, VARIANT)
    metrics = json.loads(out["metrics"].read_text())
    assert metrics["init"] == "released" and metrics["release"]["data_matches"] is True
    assert metrics["steps"] == 8 and out["figure"].stat().st_size > 0
    # its checkpoint is one a scratch run does not resume from: switching init back trains afresh
    scratch = from_dict(TINY)
    from rnr.training.autoencoder import CHECKPOINT_SECTIONS, checkpoint_config
    said = []
    assert resumable_checkpoint(out["checkpoint"], checkpoint_config(scratch, VARIANT), CHECKPOINT_SECTIONS, "t",
                                said.append) is None
    assert "train.init" in said[0]


def test_a_release_trained_with_other_params_is_refused_naming_the_key_and_both_values(release):
    changed = from_dict({**TINY, "train_autoencoder": {**TINY["train_autoencoder"], "lr": 0.002}})
    with pytest.raises(ConfigError, match=r"true_true\.pt was trained with other params.*train_autoencoder\.lr: "
                                          r"0\.001 in .*true_true\.json, 0\.002 in this run's params"):
        read_release(release["dir"], VARIANT, changed)
    renderer = {**TINY["model"]["renderer"], "width": 24}
    with pytest.raises(ConfigError, match=r"model\.renderer\.width: 16 in .*, 24 in"):
        read_release(release["dir"], VARIANT, from_dict({**TINY, "model": {**TINY["model"], "renderer": renderer}}))
    # keys that do not change the weights are not compared
    read_release(release["dir"], VARIANT, from_dict({**TINY, "train_autoencoder": {
        **TINY["train_autoencoder"], "checkpoint_every": 50, "init": "released"}}))


def test_a_damaged_replaced_or_missing_release_is_refused(release, tmp_path):
    import shutil
    copy = tmp_path / "copy"
    shutil.copytree(release["dir"], copy)
    pt, meta = release_paths(copy, VARIANT)
    data = bytearray(pt.read_bytes())
    data[-20] ^= 0xFF
    pt.write_bytes(bytes(data))
    with pytest.raises(DataError, match=r"true_true\.pt: its sha256 does not match"):
        read_release(copy, VARIANT, release["cfg"])
    with pytest.raises(DataError, match=r"false_true\.pt: no released false_true autoencoder"):
        read_release(copy, Variant(weight=False, pe=True), release["cfg"])
    # weights of another shape, with a provenance that matches them: load_model refuses them
    record = json.loads(meta.read_text())
    other = from_dict({**TINY, "model": {**TINY["model"], "encoder": {**TINY["model"]["encoder"], "width": 4}}})
    with pytest.raises(DataError, match="released weights that do not fit this model"):
        shutil.copy(release_paths(release["dir"], VARIANT)[0], pt)
        record["params"]["model"] = to_dict(other.model)
        meta.write_text(json.dumps(record))
        read_release(copy, VARIANT, other)


def test_install_reports_a_training_split_other_than_the_releases(release, resized, tmp_path):
    other = write_resized(tmp_path / "resized", seed=5)
    assert split_sha256(other) != split_sha256(resized)
    summary = install_release(release["dir"], VARIANT, release["cfg"], tmp_path / "m.pt", tmp_path / "c.ckpt", other)
    assert summary["release"]["data_matches"] is False
