"""Table I against training length: a checkpoint at step k is the k-step model; lanes and the table."""

import dataclasses
import json

import pytest

from rnr.config import from_dict
from rnr.errors import DataError
from rnr.evaluation.training_length import (
    lane_for_steps,
    length_markdown,
    model_state_equal,
    plot_training_length,
    read_length_results,
    summarise_lengths,
    train_with_snapshots,
)
from rnr.model import Variant, load_model
from rnr.training.autoencoder import train_autoencoder
from tests.conftest import tiny_room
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


def test_a_rerun_resumes_and_a_lost_snapshot_is_an_error(tiny_scene, tmp_path):
    cfg = from_dict(TINY)
    variant = Variant(weight=False, pe=False)
    snaps = {4: tmp_path / "at4.pt"}
    train_with_snapshots(cfg, variant, [tiny_scene], tmp_path / "m.pt", tmp_path / "m.ckpt", snaps)
    before = (tmp_path / "m.pt").read_bytes()
    legs = train_with_snapshots(cfg, variant, [tiny_scene], tmp_path / "m.pt", tmp_path / "m.ckpt", snaps)
    assert len(legs) == 1 and legs[0]["steps"] == 7  # nothing left to train: one empty leg
    assert (tmp_path / "m.pt").read_bytes() == before
    snaps[4].unlink()
    with pytest.raises(DataError, match="at4.pt is missing"):
        train_with_snapshots(cfg, variant, [tiny_scene], tmp_path / "m.pt", tmp_path / "m.ckpt", snaps)
    with pytest.raises(ValueError, match="strictly between"):
        train_with_snapshots(cfg, variant, [tiny_scene], tmp_path / "m.pt", tmp_path / "m.ckpt", {7: snaps[4]})


def _lane(runs, steps, seed, psnr_by_tag):
    lane = lane_for_steps(runs, steps)
    (lane / "reports" / "stages").mkdir(parents=True)
    (lane / "params.yaml").write_text(f"seed: {seed}\n")
    (lane / "seed_study_lane.json").write_text(json.dumps({"seed": seed, "overrides": {
        "train_autoencoder.steps": str(steps)}}))
    for tag, full in psnr_by_tag.items():
        (lane / "reports" / "stages" / f"eval_recon_{tag}.json").write_text(json.dumps({
            "seen": {"psnr": full + 0.1, "ssim": 0.5}, "full": {"psnr": full, "ssim": 0.4, "map_gain_db": 6.0}}))
    return lane


def test_the_table_gives_each_count_against_rnr_map_at_the_same_count(tmp_path):
    _lane(tmp_path, 600, 0, {"false_false": 17.5, "true_true": 17.8})
    _lane(tmp_path, 1800, 0, {"false_false": 18.0, "true_true": 19.5})
    summary = summarise_lengths(read_length_results(tmp_path, [1800, 600], 0, ["false_false", "true_true"]))
    assert summary["steps"] == [600, 1800]
    assert summary["by_steps"]["600"]["full_psnr_vs_rnr_map"]["true_true"] == pytest.approx(0.3)
    assert summary["by_steps"]["1800"]["full_psnr_vs_rnr_map"]["true_true"] == pytest.approx(1.5)
    text = length_markdown(summary, 0)
    assert "| 1800 | RNR-Map++" in text and "+1.50" in text and text.count("\n| ") == 5  # header and four rows
    with pytest.raises(ValueError, match="seed is 0, expected 1"):
        read_length_results(tmp_path, [600], 1, ["false_false"])
    history = [{"step": i, "loss": 1.0 / (i + 1), "psnr": 15.0 + i / 100} for i in range(120)]
    plot_training_length(summary, {"false_false": history, "true_true": history}, tmp_path / "fig" / "steps.png")
    assert (tmp_path / "fig" / "steps.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_lane_of_another_step_count_is_refused(tmp_path):
    lane = _lane(tmp_path, 600, 0, {"false_false": 17.5})
    lane.rename(lane_for_steps(tmp_path, 1200))
    with pytest.raises(ValueError, match="not a lane of train_autoencoder.steps=1200"):
        read_length_results(tmp_path, [1200], 0, ["false_false"])


def test_snapshots_of_a_decaying_learning_rate_are_refused(tiny_scene, tmp_path):
    cfg = from_dict({**TINY, "train_autoencoder": {**TINY["train_autoencoder"], "lr_final_ratio": 0.1}})
    with pytest.raises(ValueError, match="lr_final_ratio"):
        train_with_snapshots(cfg, Variant(False, False), [tiny_scene], tmp_path / "m.pt", tmp_path / "m.ckpt",
                             {3: tmp_path / "s3.pt"})
    assert not (tmp_path / "m.ckpt").exists()
