"""The training-length study (studies/training_length): a snapshot at step k is the k-step model, its stages on a
tiny project, and the table."""

import dataclasses
import json
import shutil
from pathlib import Path

import pytest

from rnr.config import from_dict, load_params
from rnr.errors import DataError
from rnr.model import Variant, load_model
from rnr.training.autoencoder import train_autoencoder
from studies.common import variant_from_tag
from studies.training_length import train
from studies.training_length.snapshots import lost_snapshots, model_state_equal, stats_at, train_with_snapshots
from studies.training_length.table import (
    eval_path,
    length_markdown,
    plot_training_length,
    read_length_results,
    summarise_lengths,
)
from tests.conftest import tiny_room
from tests.evaluation.test_seed_study import run_study
from tests.reliability.tiny_project import make_project, tiny_frames
from tests.training.test_autoencoder import TINY as AUTOENCODER_TINY

TINY = {**AUTOENCODER_TINY, "train_autoencoder": {**AUTOENCODER_TINY["train_autoencoder"], "steps": 7,
                                                   "checkpoint_every": 2}}


@pytest.fixture(scope="module")
def tiny_scene():
    return tiny_room(12, 0.25)


def _with_steps(cfg, steps):
    return dataclasses.replace(cfg, train_autoencoder=dataclasses.replace(cfg.train_autoencoder, steps=steps))


def test_the_model_at_step_k_of_a_longer_run_is_the_k_step_model(tiny_scene, tmp_path):
    cfg = from_dict(TINY)
    variant = Variant(weight=True, pe=True)
    legs = train_with_snapshots(cfg, variant, [tiny_scene], tmp_path / "long.pt", tmp_path / "long.ckpt",
                                {3: tmp_path / "at3.pt", 5: tmp_path / "at5.pt"})
    assert [leg["steps"] for leg in legs] == [3, 5, 7]  # each leg's history counts from step 0
    for k in (3, 5):
        train_autoencoder(_with_steps(cfg, k), variant, [tiny_scene], tmp_path / f"short{k}.pt",
                          tmp_path / f"short{k}.ckpt")
        assert model_state_equal(tmp_path / f"at{k}.pt", tmp_path / f"short{k}.pt")
        load_model(tmp_path / f"at{k}.pt", cfg.model, variant)  # a model file like any other
    train_autoencoder(cfg, variant, [tiny_scene], tmp_path / "plain.pt", tmp_path / "plain.ckpt")
    assert model_state_equal(tmp_path / "long.pt", tmp_path / "plain.pt")  # the legs change nothing
    assert not model_state_equal(tmp_path / "at3.pt", tmp_path / "long.pt")


def test_a_rerun_resumes_and_a_lost_snapshot_is_found(tiny_scene, tmp_path):
    cfg = from_dict(TINY)
    variant = Variant(weight=False, pe=False)
    snaps = {4: tmp_path / "at4.pt"}
    train_with_snapshots(cfg, variant, [tiny_scene], tmp_path / "m.pt", tmp_path / "m.ckpt", snaps)
    before = (tmp_path / "m.pt").read_bytes()
    legs = train_with_snapshots(cfg, variant, [tiny_scene], tmp_path / "m.pt", tmp_path / "m.ckpt", snaps)
    assert len(legs) == 1 and legs[0]["steps"] == 7  # nothing left to train: one empty leg
    assert (tmp_path / "m.pt").read_bytes() == before
    assert lost_snapshots(tmp_path / "m.ckpt", cfg, variant, snaps) == []
    snaps[4].unlink()
    assert lost_snapshots(tmp_path / "m.ckpt", cfg, variant, snaps) == [4]
    assert lost_snapshots(tmp_path / "m.ckpt", _with_steps(cfg, 9), variant, snaps) == []  # would not resume
    with pytest.raises(DataError, match="at4.pt is missing"):
        train_with_snapshots(cfg, variant, [tiny_scene], tmp_path / "m.pt", tmp_path / "m.ckpt", snaps)
    with pytest.raises(ValueError, match="strictly between"):
        train_with_snapshots(cfg, variant, [tiny_scene], tmp_path / "m.pt", tmp_path / "m.ckpt", {7: snaps[4]})


def test_snapshots_of_a_decaying_learning_rate_are_refused(tiny_scene, tmp_path):
    cfg = from_dict({**TINY, "train_autoencoder": {**TINY["train_autoencoder"], "lr_final_ratio": 0.1}})
    with pytest.raises(ValueError, match="lr_final_ratio"):
        train_with_snapshots(cfg, Variant(False, False), [tiny_scene], tmp_path / "m.pt", tmp_path / "m.ckpt",
                             {3: tmp_path / "s3.pt"})
    assert not (tmp_path / "m.ckpt").exists()


def _eval_json(results: Path, steps: int, tag: str, full: float) -> None:
    path = eval_path(results, steps, tag)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"steps": steps, "seen": {"psnr": full + 0.1, "ssim": 0.5},
                                "full": {"psnr": full, "ssim": 0.4, "map_gain_db": 6.0}}))


def test_the_table_gives_each_count_against_rnr_map_at_the_same_count(tmp_path):
    for steps, by_tag in ((600, {"false_false": 17.5, "true_true": 17.8}), (1800, {"false_false": 18.0,
                                                                                 "true_true": 19.5})):
        for tag, full in by_tag.items():
            _eval_json(tmp_path, steps, tag, full)
    summary = summarise_lengths(read_length_results(tmp_path, [1800, 600], ["true_true", "false_false"]))
    assert summary["steps"] == [600, 1800]
    assert summary["by_steps"]["600"]["full_psnr_vs_rnr_map"]["true_true"] == pytest.approx(0.3)
    assert summary["by_steps"]["1800"]["full_psnr_vs_rnr_map"]["true_true"] == pytest.approx(1.5)
    text = length_markdown(summary, 0)
    assert "| 1800 | RNR-Map++" in text and "+1.50" in text and text.count("\n| ") == 5  # header and four rows
    history = [{"step": i, "loss": 1.0 / (i + 1), "psnr": 15.0 + i / 100} for i in range(120)]
    plot_training_length(summary, {"false_false": history, "true_true": history}, tmp_path / "fig" / "steps.png")
    assert (tmp_path / "fig" / "steps.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert stats_at(history, 100)["final_loss"] == pytest.approx(sum(1.0 / (i + 1) for i in range(90, 100)) / 10,
                                                                 abs=1e-5)
    eval_path(tmp_path, 600, "false_false").write_text(json.dumps({"steps": 1200}))
    with pytest.raises(DataError, match="the result of steps=1200, expected 600"):
        read_length_results(tmp_path, [600], ["false_false"])
    with pytest.raises(DataError, match="eval_recon_2400_false_false.json: missing"):
        read_length_results(tmp_path, [2400], ["false_false"])


def test_the_stages_on_a_tiny_project(tmp_path, monkeypatch):
    """train (to 4 steps, a snapshot at 2) -> eval_recon of both counts -> aggregate, one variant, as
    studies/training_length/dvc.yaml runs them, in process."""
    project = make_project(tmp_path / "p", {"train": [tiny_frames(11)], "test": [tiny_frames(12)]},
                           {"train_autoencoder": {"checkpoint_every": 1}})
    monkeypatch.chdir(project)
    lines = run_study(project, "training_length", "steps: [4, 2]\nvariants: [true_true]\n")
    assert len(lines) == 4 and "at 4 steps" in lines[-1]
    models = Path("studies/training_length/models/true_true")
    assert sorted(p.name for p in models.iterdir()) == ["2.pt", "4.pt"]
    record = json.loads(Path("studies/training_length/results/train_true_true.json").read_text())
    assert record["steps"] == [2, 4] and set(record["at"]) == {"2", "4"}
    summary = json.loads(Path("studies/training_length/summary.json").read_text())
    assert summary["steps"] == [2, 4] and summary["train_seed"] == 0
    assert Path("studies/training_length/recon_steps.png").stat().st_size > 1000
    assert "| 2 | RNR-Map++" in Path("studies/training_length/recon_steps.md").read_text()
    shutil.rmtree(models)  # DVC removes the outputs before a re-run: the snapshot comes from the persistent copy
    train.main(load_params(), variant_from_tag("true_true"), Path("data/resized"), models,
               Path("studies/training_length/checkpoints/true_true"), Path("m.json"), Path("h.json"))
    assert model_state_equal(models / "2.pt", Path("studies/training_length/checkpoints/true_true/step2.pt"))
