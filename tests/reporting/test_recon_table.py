import numpy as np
import pytest

from rnr.reporting.recon_table import (
    PAPER_TABLE_I,
    VARIANT_ORDER,
    baseline_markdown,
    map_contribution_markdown,
    ordinal,
    plot_recon_samples,
    plot_weight_maps,
    recon_metrics,
    relative_log_weights,
    table_latex,
    table_markdown,
)


def fake_results(with_lpips: bool):
    results = {}
    for k, tag in enumerate(VARIANT_ORDER):
        row = {"psnr": 18.0 + k, "ssim": 0.6 + 0.01 * k}
        if with_lpips:
            row["lpips"] = 0.5 - 0.01 * k
        results[tag] = {"seen": dict(row), "full": dict(row, map_gain_db=0.1 * k), "observed_cells_median": 100 + k}
    return results


def test_markdown_table_has_ours_beside_the_paper_and_says_why_lpips_is_missing():
    metrics = recon_metrics(fake_results(with_lpips=False))
    md = table_markdown(metrics, "the lpips package is not installed")
    lines = [line for line in md.splitlines() if line.startswith("| ✓") or line.startswith("| ✗")]
    assert len(lines) == 4
    assert "21.00 (19.11)" in lines[-1]  # RNR-Map++ row: ours (paper)
    assert f"n/a ({PAPER_TABLE_I['true_true']['full'][2]:.3f})" in lines[-1]
    assert "LPIPS n/a: the lpips package is not installed" in md


def test_latex_table_bolds_the_best_and_keeps_the_paper_layout():
    tex = table_latex(recon_metrics(fake_results(with_lpips=True)))
    assert tex.startswith(r"\begin{tabular}{cc|cccccc}") and tex.rstrip().endswith(r"\end{tabular}")
    last = [line for line in tex.splitlines() if line.startswith(r"\checkmark & \checkmark")][0]
    assert r"\textbf{21.000}" in last and r"\textbf{0.470}" in last  # best PSNR and lowest LPIPS
    assert tex.count(r"\\") >= 6


def test_map_contribution_rows():
    md = map_contribution_markdown(recon_metrics(fake_results(with_lpips=False)))
    assert "| RNR-Map++ (weight + PE) | +0.30 | 103 | n/a |" in md  # maps built without logit stats
    assert "| RNR-Map (no weight, no PE) | +0.00 | 100 | — (no weights) |" in md


def test_map_contribution_shows_a_weight_head_stuck_at_the_bound():
    results = fake_results(with_lpips=False)
    results["true_true"].update(logit_std=0.0, logit_saturated=1.0)
    results["true_false"].update(logit_std=1.234, logit_saturated=0.088)
    metrics = recon_metrics(results)
    assert metrics["recon"]["true_true"]["logit_saturated"] == 1.0
    md = map_contribution_markdown(metrics)
    assert "| RNR-Map++ (weight + PE) | +0.30 | 103 | 0.00 / 100% |" in md
    assert "| weight only | +0.10 | 101 | 1.23 / 9% |" in md


def test_missing_variant_fails_loudly():
    results = fake_results(with_lpips=False)
    del results["true_false"]
    with pytest.raises(KeyError, match="true_false"):
        recon_metrics(results)


def test_weight_maps_are_drawn_relative_to_uniform_over_the_weighed_pixels(tmp_path):
    beta = np.zeros((3, 4))
    beta[:, 1:] = 1 / 9  # uniform over the 9 weighed pixels
    np.testing.assert_allclose(relative_log_weights(beta)[:, 1:], 0.0, atol=1e-12)
    assert np.isnan(relative_log_weights(beta)[:, 0]).all()
    mask = np.where(beta > 0, 0.5 / 8, 0.0)
    mask[0, 1] = 0.5  # half the weight on one pixel
    rel = relative_log_weights(mask)
    assert rel[0, 1] == pytest.approx(np.log10(0.5 * 9)) and rel[2, 3] == pytest.approx(np.log10(0.5 / 8 * 9))
    plot_weight_maps(np.zeros((2, 3, 4, 3), np.uint8), np.stack([beta, mask]), tmp_path / "w.png")
    assert (tmp_path / "w.png").stat().st_size > 0


def test_the_oracle_and_depth_columns_come_from_the_results_and_say_which_frames():
    results = fake_results(with_lpips=False)
    for k, tag in enumerate(VARIANT_ORDER):
        for s in ("seen", "full"):
            results[tag][s] |= {"oracle_psnr": 17.5, "oracle_ssim": 0.55, "psnr_over_oracle": 0.5 + k,
                                "depth_abs_m": 0.2 - 0.01 * k, "depth_abs_rel": 0.1, "frames": 120}
        results[tag]["full"]["stride"] = 10
    m = recon_metrics(results)
    assert m["recon"]["oracle"] == {"seen": {"psnr": 17.5, "ssim": 0.55, "frames": 120},
                                    "full": {"psnr": 17.5, "ssim": 0.55, "frames": 120, "stride": 10}}
    proposed = m["recon"]["true_true"]["full"]
    assert proposed["psnr_over_oracle"] == 3.5 and proposed["depth_abs_m"] == 0.17
    md = baseline_markdown(m)
    assert "| RNR-Map++ (weight + PE) | +3.50 | +3.50 | 0.170 | 0.170 | 0.100 |" in md
    assert "Full PSNR 17.50 dB / SSIM 0.550 over 120 frames (every 10th frame of each test scene" in md
    assert baseline_markdown(recon_metrics(fake_results(with_lpips=False))) == ""  # results from before the oracle


def _samples(n=2, h=6, w=8, depth=True):
    rng = np.random.default_rng(0)
    gt = rng.integers(0, 255, (n, h, w, 3), dtype=np.uint8)
    out = {"frames": np.arange(n), "gt": gt, "pred": gt // 2}
    if depth:
        sensor = np.full((n, h, w), 2500, np.uint16)
        sensor[:, 0] = 0  # the top row has no sensor depth
        out |= {"oracle": np.zeros_like(gt), "depth": np.full((n, h, w), 1.5, np.float32), "gt_depth": sensor}
    return out


@pytest.mark.parametrize("depth", [True, False])
def test_the_recon_figure_shows_the_oracle_and_the_rendered_depth_beside_the_sensors(monkeypatch, tmp_path, depth):
    import rnr.reporting.recon_table as recon_table

    shown = {}
    monkeypatch.setattr(recon_table, "save_figure", lambda fig, path: shown.update(fig=fig))
    samples = {"false_false": _samples(depth=depth), "true_true": _samples(depth=depth)}
    plot_recon_samples(samples, tmp_path / "f.png", {"false_false": "RNR-Map (no weight, no PE)",
                                                     "true_true": "RNR-Map++ (weight + PE)"})
    axes = np.array(shown["fig"].axes).reshape(2, -1)
    titles = [ax.get_title() for ax in axes[0]]
    if not depth:  # samples written before the depth and the oracle: the colour columns alone
        assert titles == ["ground truth", "RNR-Map (no weight, no PE)", "RNR-Map++ (weight + PE)"]
        return
    assert titles == ["ground truth", "oracle: mean colour", "RNR-Map (no weight, no PE)", "RNR-Map++ (weight + PE)",
                      "sensor depth", "depth, RNR-Map", "depth, RNR-Map++"]
    sensor = axes[1, 4].get_images()[0]
    shown_depth = np.ma.filled(sensor.get_array(), np.nan)  # matplotlib masks the NaN (drawn grey)
    assert np.isnan(shown_depth[0]).all() and shown_depth[1, 0] == pytest.approx(2.5)
    assert sensor.get_clim() == axes[1, 5].get_images()[0].get_clim() == (0.0, 2.5)  # one depth scale per row


def test_a_real_scenes_table_one_has_the_same_columns_without_the_papers_numbers():
    metrics = recon_metrics(fake_results(with_lpips=False))
    ours, theirs = table_markdown(metrics, paper=False).splitlines(), table_markdown(metrics).splitlines()
    assert ours[:2] == theirs[:2] and all(line.count("|") == 9 for line in ours[:6])
    assert "(" not in "".join(ours[2:6]) and "paper" not in table_markdown(metrics, paper=False)
    assert [ordinal(n) for n in (1, 2, 3, 4, 6, 11, 12, 13, 21, 22, 101, 112)] == [
        "1st", "2nd", "3rd", "4th", "6th", "11th", "12th", "13th", "21st", "22nd", "101st", "112th"]
