"""Table I over training seeds: lane preparation, reading results and the statistics over seeds."""

import json
import math
import subprocess
from pathlib import Path

import numpy as np
import pytest
import yaml

from rnr.evaluation.seed_study import (
    apply_overrides,
    check_same_overrides,
    lane_dir,
    lane_overrides,
    markdown,
    params_seed,
    prepare_lane,
    read_results,
    result_path,
    summarise,
    t_interval,
    variant_args,
)

REAL_PARAMS = Path(__file__).resolve().parents[2] / "params.yaml"


def _git_repo(root: Path, params: str = "# profile\nseed: 0\nweight: true\n") -> Path:
    """A tiny repository with params, a stage file, a committed report and resized data."""
    root.mkdir()
    (root / "params.yaml").write_text(params)
    (root / "stages").mkdir()
    (root / "stages" / "x.py").write_text("print('x')\n")
    (root / "reports" / "stages").mkdir(parents=True)
    result_path(root, "true_true").write_text("{}")
    (root / "data" / "resized").mkdir(parents=True)
    subprocess.run(["git", "init", "-q", str(root)], check=True)
    subprocess.run(["git", "-C", str(root), "add", "params.yaml", "stages", "reports"], check=True)
    return root


def _eval_json(root: Path, tag: str, full: float, seen: float, saturated: float | None = None) -> None:
    path = result_path(root, tag)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"seen": {"psnr": seen, "ssim": 0.5, "frames": 12},
                                "full": {"psnr": full, "ssim": 0.4, "frames": 12, "map_gain_db": full - 11.0}}))
    if saturated is not None:
        (root / "reports" / "stages" / f"train_autoencoder_{tag}.json").write_text(
            json.dumps({"logit_saturated": saturated, "logit_std": 0.25}))


def test_prepare_lane_sets_the_seed_links_the_data_and_leaves_reports_behind(tmp_path):
    repo = _git_repo(tmp_path / "repo")
    (repo / "stages" / "x.py").write_text("print('edited')\n")  # the working tree's version is copied
    lane = prepare_lane(repo, lane_dir(tmp_path / "runs", 3), 3)
    assert lane == tmp_path / "runs" / "seed3"
    assert params_seed(lane) == 3 and "weight: true" in (lane / "params.yaml").read_text()
    assert (lane / "stages" / "x.py").read_text() == "print('edited')\n"
    assert (lane / "data" / "resized").resolve() == (repo / "data" / "resized").resolve()
    assert not result_path(lane, "true_true").exists()  # the repository's results are not the lane's
    prepare_lane(repo, lane, 3)  # again: refreshes, keeps the link
    assert (lane / "data" / "resized").is_symlink()


def test_prepare_lane_needs_the_resized_data(tmp_path):
    repo = _git_repo(tmp_path / "repo")
    (repo / "data" / "resized").rmdir()
    with pytest.raises(FileNotFoundError, match="dvc repro resize"):
        prepare_lane(repo, tmp_path / "lane", 1)


def test_variant_args_reject_unknown_tags():
    assert variant_args("true_false") == ("true", "false")
    with pytest.raises(ValueError, match="unknown variant"):
        variant_args("true_maybe")


def test_read_results_names_the_missing_file_and_checks_the_seed(tmp_path):
    root = tmp_path / "lane"
    root.mkdir()
    (root / "params.yaml").write_text("seed: 2\n")
    with pytest.raises(FileNotFoundError, match="eval_recon_false_false.json"):
        read_results({2: root}, ["false_false"])
    with pytest.raises(ValueError, match="seed is 2, expected 5"):
        read_results({5: root}, ["false_false"])


def test_summary_over_seeds_and_paired_differences(tmp_path):
    full = {"false_false": [17.0, 18.0, 16.0], "true_true": [17.5, 19.0, 16.9]}
    roots = {}
    for i, seed in enumerate((0, 1, 2)):
        root = tmp_path / f"s{seed}"
        root.mkdir()
        (root / "params.yaml").write_text(f"seed: {seed}\n")
        for tag, values in full.items():
            _eval_json(root, tag, values[i], values[i] + 0.1, saturated=0.5 if tag == "true_true" else None)
        roots[seed] = root
    summary = summarise(read_results(roots, ["false_false", "true_true"]))
    assert summary["seeds"] == [0, 1, 2]
    tt = summary["variants"]["true_true"]
    assert tt["full_psnr"]["mean"] == pytest.approx(np.mean(full["true_true"]))
    assert tt["full_psnr"]["std"] == pytest.approx(np.std(full["true_true"], ddof=1))
    assert tt["seen_full_gap_max"] == pytest.approx(0.1)
    assert tt["logit_saturated"]["values"] == [0.5, 0.5, 0.5] and tt["logit_std"]["mean"] == pytest.approx(0.25)
    assert "logit_std" not in summary["variants"]["false_false"]
    diff = summary["full_psnr_vs_rnr_map"]["true_true"]
    assert diff["values"] == pytest.approx([0.5, 1.0, 0.9])
    assert diff["wins"] == 3
    half = 4.303 * np.std([0.5, 1.0, 0.9], ddof=1) / math.sqrt(3)
    assert diff["ci95"] == pytest.approx([0.8 - half, 0.8 + half])
    text = markdown(summary)
    assert "| RNR-Map++ (weight + PE) | 17.80 ± 1.08 | 17.50 / 19.00 / 16.90 |" in text
    assert "+0.50 / +1.00 / +0.90" in text and "3 of 3" in text and "50% (0.25) / 50% (0.25)" in text


def test_one_seed_has_no_spread_or_interval():
    assert t_interval([1.0]) is None
    results = {0: {t: {"full_psnr": p, "seen_psnr": p, "full_ssim": 0.5, "seen_ssim": 0.5, "map_gain_db": 1.0}
                   for t, p in (("false_false", 17.0), ("false_true", 18.0))}}
    summary = summarise(results)
    assert summary["variants"]["false_true"]["full_psnr"]["std"] is None
    assert summary["full_psnr_vs_rnr_map"]["false_true"]["ci95"] is None
    assert "n/a (one seed)" in markdown(summary)


def test_lane_overrides_set_params_and_are_recorded(tmp_path):
    repo = _git_repo(tmp_path / "repo", REAL_PARAMS.read_text())
    lane = prepare_lane(repo, tmp_path / "lane", 4, {"train_autoencoder.steps": "1800", "pe": "false"})
    params = yaml.safe_load((lane / "params.yaml").read_text())
    assert params["seed"] == 4 and params["train_autoencoder"]["steps"] == 1800 and params["pe"] is False
    assert lane_overrides(lane) == {"train_autoencoder.steps": "1800", "pe": "false"}
    assert lane_overrides(repo) == {}
    with pytest.raises(ValueError, match="ran with overrides"):
        check_same_overrides({0: repo, 4: lane})
    assert check_same_overrides({4: lane}) == {"train_autoencoder.steps": "1800", "pe": "false"}


@pytest.mark.parametrize("key, value, error", [
    ("train_autoencoder.stepz", "10", "no param 'train_autoencoder.stepz'"),
    ("model.encoder", "3", "is a section"),
    ("train_autoencoder.steps", "many", "steps"),
])
def test_bad_overrides_name_the_key(tmp_path, key, value, error):
    params = tmp_path / "params.yaml"
    params.write_text(REAL_PARAMS.read_text())
    with pytest.raises((KeyError, ValueError), match=error):
        apply_overrides(params, {key: value})


def test_the_seed_is_not_an_override(tmp_path):
    repo = _git_repo(tmp_path / "repo", REAL_PARAMS.read_text())
    with pytest.raises(KeyError, match="seed is the lane's own"):
        prepare_lane(repo, tmp_path / "lane", 1, {"seed": "3"})
