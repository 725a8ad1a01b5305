"""studies/renderer_design: its axes, each design's baseline on the same seed, the summary and its table."""

import json

import pytest

from rnr.config import Config, ConfigError
from studies.renderer_design import aggregate, design

FOUND = {"paper": {}, "feature": {"model.renderer.composite": "feature"},
         "paper_seed1": {"train_seed": 1}, "feature_seed1": {"model.renderer.composite": "feature", "train_seed": 1}}


def _own(monkeypatch, **own):
    monkeypatch.setattr(design, "study_file", lambda _name: own)


def test_designs_follow_compare_and_reject_unknown_names_and_an_uncompared_baseline(monkeypatch):
    _own(monkeypatch, designs=FOUND, compare=["feature", "paper"], baseline="paper")
    assert list(design.designs()) == ["feature", "paper"]
    _own(monkeypatch, designs=FOUND, compare=["feature", "nope"], baseline="paper")
    with pytest.raises(ConfigError, match="compare"):
        design.designs()
    _own(monkeypatch, designs=FOUND, compare=["feature"], baseline="paper")
    with pytest.raises(ConfigError, match="baseline 'paper' is not compared"):
        design.designs()
    _own(monkeypatch, designs=[1], compare=["feature"], baseline="paper")
    with pytest.raises(ConfigError, match="designs must map"):
        design.designs()


def test_design_config_applies_the_changes_strictly(monkeypatch):
    _own(monkeypatch, designs={**FOUND, "bad": {"model.renderer.nope": 1}}, compare=["paper", "feature", "bad"],
         baseline="paper")
    assert design.design_config(Config(), "feature").model.renderer.composite == "feature"
    assert design.design_config(Config(), "paper") == Config()
    with pytest.raises(ConfigError, match="model.renderer.nope"):
        design.design_config(Config(), "bad")
    with pytest.raises(ConfigError, match="unknown design 'other'"):
        design.design_config(Config(), "other")


def test_each_design_meets_the_baseline_on_its_own_seed():
    assert aggregate.baseline_of("feature", FOUND, "paper") == "paper"
    assert aggregate.baseline_of("feature_seed1", FOUND, "paper") == "paper_seed1"
    assert aggregate.baseline_of("paper_seed1", FOUND, "paper") == "paper_seed1"
    with pytest.raises(ConfigError, match="no baseline to meet"):
        aggregate.baseline_of("feature_seed1", {k: FOUND[k] for k in ("paper", "feature_seed1")}, "paper")


def test_summary_and_table_from_the_evaluations(tmp_path):
    for name, psnr in (("paper", 19.0), ("feature", 20.0), ("paper_seed1", 18.5), ("feature_seed1", 19.0)):
        (tmp_path / name).mkdir()
        full = {"psnr": psnr, "ssim": 0.5, "oracle_psnr": 21.0, "psnr_over_oracle": psnr - 21.0, "depth_abs_m": 0.3,
                "frames": 120}
        scenes = {"a": {"full": {"psnr": psnr}}, "b": {"full": {"psnr": 20.0 if "seed1" in name else psnr - 1.0}}}
        (tmp_path / name / "eval_recon_true_true.json").write_text(
            json.dumps({"full": full, "seen": {**full, "psnr": psnr + 0.2}, "scenes": scenes}))
    out = aggregate.summarise(tmp_path, FOUND, ["true_true"], "paper")
    assert out["vs_baseline"]["feature"]["true_true"]["psnr"] == pytest.approx(1.0)
    assert out["vs_baseline"]["feature_seed1"]["against"] == "paper_seed1"
    assert out["vs_baseline"]["feature_seed1"]["true_true"]["psnr"] == pytest.approx(0.5)
    assert out["vs_baseline"]["feature"]["true_true"]["scenes_ahead"] == 2
    assert out["vs_baseline"]["feature_seed1"]["true_true"]["scenes_ahead"] == 1
    assert set(out["vs_baseline"]) == {"feature", "feature_seed1"}
    assert out["runs"]["paper"]["true_true"]["seen_minus_full"] == pytest.approx(0.2)
    table = aggregate.markdown(out, FOUND).splitlines()
    assert len(table) == 6
    changes = "`model.renderer.composite: feature`, `train_seed: 1`"
    assert f"| feature_seed1 | {changes} | true_true | 19.00 dB | -2.00 |" in table[5]
    assert table[5].endswith("| +0.50 dB (paper_seed1) | 1 of 2 |") and table[2].endswith("|  |  |")
    (tmp_path / "paper" / "eval_recon_true_true.json").unlink()
    with pytest.raises(ConfigError, match="eval_recon@paper-true_true"):
        aggregate.summarise(tmp_path, FOUND, ["true_true"], "paper")
