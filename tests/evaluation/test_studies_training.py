"""studies/training.py: a study's training writes the model and its labelled summary, and matches the trainer."""

import json

from rnr.config import from_dict
from rnr.data.store import save_scene
from rnr.model import Variant
from studies.training import train_study_model
from tests.conftest import tiny_room

TINY = {
    "model": {"map": {"size": 48}, "encoder": {"width": 8, "latent_dim": 8, "pe_bands": 2},
              "renderer": {"layers": 2, "width": 16, "pe_bands": 2, "samples": 8, "composite": "feature",
                           "lookup": "normalised", "feature_dim": 6}},
    "train_autoencoder": {"steps": 4, "rays": 64, "clip_frames": 4, "clip_stride": 1, "checkpoint_every": 2},
}


def test_train_study_model_writes_the_model_and_a_labelled_summary(tmp_path):
    scene = tiny_room(12, 0.25)
    (tmp_path / "resized" / "train").mkdir(parents=True)
    save_scene(tmp_path / "resized" / "train" / "room.npz", scene)
    index = {"splits": {"train": {"scenes": [{"file": "room.npz"}]}}}
    (tmp_path / "resized" / "index.json").write_text(json.dumps(index))
    cfg = from_dict(TINY)
    summary = train_study_model(cfg, Variant(True, True), tmp_path / "resized", tmp_path / "m.pt", tmp_path / "c.ckpt",
                                tmp_path / "train.json", {"design": "feature_normalised"})
    assert isinstance(summary, dict) and summary["steps"] == 4 and "history" not in summary
    written = json.loads((tmp_path / "train.json").read_text())
    assert written["design"] == "feature_normalised" and written["variant"] == "true_true"
    assert written["final_loss"] == summary["final_loss"] and (tmp_path / "m.pt").is_file()
