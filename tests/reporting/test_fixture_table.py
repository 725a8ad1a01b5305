import pytest

from rnr.reporting.fixture_table import fixture_recon_markdown, plot_fixture_samples


def result(psnr):
    return {"seen": {"psnr": psnr + 1, "ssim": 0.5, "frames": 5}, "unseen": {"psnr": psnr, "ssim": 0.4, "frames": 44},
            "full": {"psnr": psnr + 0.1, "ssim": 0.41, "frames": 49, "map_gain_db": 2.5},
            "map": {"observed_cells": 181}}


def test_rows_follow_table_one_with_the_synthetic_column_when_given():
    results = {"true_true": result(14.0), "false_false": result(13.0)}
    table = fixture_recon_markdown(results, {"false_false": 19.25, "true_true": 20.36}, "no lpips").splitlines()
    assert table[0].count("|") == table[1].count("|") == table[2].count("|") == 12
    assert table[2] == "| ✗ | ✗ | 14.00 | 0.500 | 13.00 | 0.400 | 13.10 | 0.410 | +2.50 | 181 | 19.25 |"
    assert table[3].startswith("| ✓ | ✓ | 15.00 |") and table[3].endswith("| 20.36 |")
    assert "5 Seen (the map's 10 %), 44 Unseen, 49 Full" in table[5] and "LPIPS n/a: no lpips." in table[5]
    plain = fixture_recon_markdown(results).splitlines()
    assert plain[0].count("|") == 11 and "synthetic" not in plain[0]


def test_the_figure_is_written(tmp_path):
    import numpy as np

    gt, pred = np.zeros((2, 8, 10, 3), np.uint8), np.full((2, 8, 10, 3), 200, np.uint8)
    sample = {"frames": np.array([3, 9]), "gt": gt, "pred": pred}
    plot_fixture_samples({"false_false": sample, "true_true": sample}, tmp_path / "f.png")
    assert (tmp_path / "f.png").stat().st_size > 1000


@pytest.mark.parametrize("missing", ["seen", "full"])
def test_a_result_without_a_set_is_an_error(missing):
    r = result(13.0)
    del r[missing]
    with pytest.raises(KeyError):
        fixture_recon_markdown({"false_false": r})
