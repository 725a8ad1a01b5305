"""studies/sim_to_real: its designs (the committed params), the real scene folders its stage reads, and the summary of
the synthetic and real evaluations against the baseline."""

import json

import pytest

from rnr.config import Config, ConfigError
from studies.renderer_design.design import design_config, designs, variants
from studies.sim_to_real import aggregate
from studies.sim_to_real.study import STUDY


def test_the_committed_designs_are_the_default_training_and_one_with_photometric_augmentation():
    found = designs(STUDY)
    assert list(found) == ["baseline", "photometric"] and variants(STUDY) == ["true_true"]
    assert design_config(Config(), "baseline", STUDY) == Config()
    augmented = design_config(Config(), "photometric", STUDY).train_autoencoder.photometric
    assert augmented.enabled and augmented.exposure_stops > 0 and augmented.jpeg_quality_min > 0


def _write(root, name, synthetic, real):
    (root / name).mkdir()
    row = {"ssim": 0.5, "depth_abs_m": 0.3}
    (root / name / "eval_recon_true_true.json").write_text(json.dumps(
        {"full": {**row, "psnr": synthetic, "psnr_over_oracle": synthetic - 21}}))
    (root / name / "eval_real_true_true.json").write_text(json.dumps(
        {"scenes": {s: {"full": {**row, "psnr": p, "psnr_over_oracle": p - 14}} for s, p in real.items()}}))


def test_summary_holds_each_scene_set_and_its_difference_to_the_baseline(tmp_path):
    _write(tmp_path, "baseline", 20.0, {"room": 14.0, "office": 11.0})
    _write(tmp_path, "photometric", 19.5, {"room": 15.0, "office": 11.5})
    out = aggregate.summarise(tmp_path, ["baseline", "photometric"], ["true_true"], "baseline")
    assert list(out["runs"]["photometric"]["true_true"]) == [aggregate.SYNTHETIC, "room", "office"]
    diff = out["vs_baseline"]["photometric"]["true_true"]
    assert diff[aggregate.SYNTHETIC]["psnr"] == pytest.approx(-0.5) and diff["room"]["psnr"] == pytest.approx(1.0)
    assert "baseline" not in out["vs_baseline"]
    table = aggregate.markdown(out)
    assert "| photometric | true_true | room | 15.00 dB | +1.00 | 0.500 | 0.300 m | +1.00 dB | +0.000 m |" in table
    with pytest.raises(ConfigError, match="eval_real@other-true_true"):
        (tmp_path / "other").mkdir()
        (tmp_path / "other" / "eval_recon_true_true.json").write_text(
            (tmp_path / "baseline" / "eval_recon_true_true.json").read_text())
        aggregate.summarise(tmp_path, ["baseline", "other"], ["true_true"], "baseline")
