import copy
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from rnr.config import Config, deep_merge, from_dict, to_dict
from rnr.errors import DataError
from rnr.reporting.environment import data_summary, detect_profile, param_diffs
from rnr.reporting.reading import targets
from rnr.reporting.recon_table import VARIANT_ORDER, recon_metrics
from rnr.reporting.report import INPUTS, RunInfo, collect, load_inputs, render_from_metrics, write_report
from stages.report import render
from tests.real_scenes import real_json

REPO = Path(__file__).resolve().parents[2]


def recon_json():
    results = {}
    for k, tag in enumerate(VARIANT_ORDER):
        row = {"psnr": 18.0 + 0.4 * k, "ssim": 0.62 + 0.01 * k}
        results[tag] = {"seen": dict(row, psnr=row["psnr"] + 0.05), "full": dict(row, map_gain_db=0.5 + k),
                        "observed_cells_median": 400}
    return recon_metrics(results)


def localization_json(rr_pf=0.982):
    def row(e_dist, e_ori, rr, ms):
        return {"e_dist": e_dist, "e_ori": e_ori, "rr": rr, "ms": ms, "frames": 600}

    return {"localization": {"rnr_map": row(0.412, 15.2, 0.861, 21.4), "rnr_map_pf": row(0.171, 6.1, 0.944, 27.9),
                             "rnr_map_pp": row(0.338, 11.7, 0.902, 22.6),
                             "rnr_map_pp_pf": row(0.131, 4.52, rr_pf, 28.7),
                             "loc_nerf": dict(row(1.205, 38.9, 0.517, 1873.0), note="100 particles at most on the CPU"),
                             "frames": 600, "scenes": 6},
            "failure_headings": {"rnr_map": {"frames": 600, "failures": 83, "near_0": 0.3, "near_90": 0.4,
                                             "near_180": 0.3, "residual_deg": 4.2},
                                 "rnr_map_pp_pf": {"frames": 600, "failures": 0, "near_0": None, "near_90": None,
                                                   "near_180": None, "residual_deg": None}},
            "paired": {"rnr_map_pp_vs_rnr_map": {"frames": 600, "rr_a": 0.861, "rr_b": 0.902, "only_a": 20,
                                                 "only_b": 45, "rr_p": 0.0027, "e_dist_diff": -0.074,
                                                 "b_closer": 350, "e_dist_p": 1.2e-5}}}


def navigation_json(nav_k_lab=17):
    return {"navigation": {"rnr_nav": {"laboratory": {"k": nav_k_lab, "n": 20}, "corridor": {"k": 7, "n": 12},
                                       "loc_ms": 41.2},
                           "rnr_map_optim": {"laboratory": {"k": 6, "n": 20}, "corridor": {"k": 2, "n": 12},
                                             "total": {"k": 8, "n": 32}, "loc_ms": 262.5}}}


def bench_json():
    return {"bench": {"f_reg_ms": 9.7, "localization_pf_ms": 28.7, "loc_nerf_ms": 1873.0, "optim_ms": 262.5,
                      "loc_nerf_ratio": 1873.0 / 28.7, "optim_ratio": 262.5 / 28.7, "device": "cpu (2 threads)",
                      "scaling": {"map_128": 28.7}}}


def replay_json():
    def track(e_dist, rr, **extra):
        return {"e_dist": e_dist, "e_ori": 12.5, "rr": rr, "ms": 51.6, "e_dist_median": 0.2, "frames": 300, **extra}

    def env(rr_nav):
        checks = [{"frame": 0, "found": False, "reason": "ambiguous"}, {"frame": 9, "found": True, "x": 1.0}]
        return {"drive_frames": 300, "localization_pf": track(3.78, 0.237),
                "localization_correlation": track(3.43, 0.107),
                "localization_nav": track(0.15, rr_nav, start_checks=checks),
                "occupancy": {"obstacle_recall": 0.44, "free_precision": 0.896, "free_coverage": 0.964,
                              "shape": [4, 5]}}

    return {"replay": {"laboratory": env(0.97), "corridor": env(0.9)}, "seconds": 126.0}


def real_bag_json(rr_pp_pf=0.93):
    def row(e_dist, rr):
        return {"e_dist": e_dist, "e_ori": 8.5, "rr": rr, "ms": 31.0, "e_dist_median": 0.2, "frames": 261}

    return {"real_bag": {"rnr_map": row(0.9, 0.41), "rnr_map_pf": row(0.35, 0.88), "rnr_map_pp": row(0.7, 0.55),
                         "rnr_map_pp_pf": row(0.21, rr_pp_pf)},
            "log": {"bag": "data/real_bag", "frames": 373, "mapping_frames": 112, "map_frames": 11,
                    "localized_frames": 261, "gravity": {"mode": "auto", "up": [0.0, 1.0, 0.0]},
                    "odometry_alone": {"e_dist": 0.62, "rr": 0.45, "end_error_m": 1.2}}}


def manifest_json():
    scene = {"name": "synth_test_000", "frames": list(range(198)), "dropped": {"invalid_pose": [67, 139]}}
    return {"splits": {"train": {"source": "synthetic", "scenes": [dict(scene, name="synth_train_000")]},
                       "test": {"source": "synthetic", "scenes": [scene]}}}


def write_inputs(root: Path, **overrides) -> Path:
    files = {"reports/recon.json": recon_json(), "reports/localization.json": localization_json(),
             "reports/navigation.json": navigation_json(), "reports/bench.json": bench_json(),
             "reports/replay.json": replay_json(), "reports/real_bag.json": real_bag_json(),
             "data/prepared/manifest.json": manifest_json(),
             "reports/stages/prepare_data.json": {"seconds": 320.5, "train": {"scenes": 24}},
             "reports/stages/train_autoencoder_true_true.json": {"seconds": 397.4, "steps": 600},
             "reports/stages/eval_recon_true_true.json": {"lpips_available": False, "lpips_reason": "no lpips"}}
    files.update(overrides)
    for name, data in files.items():
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_text(json.dumps(data))
    return root


def build(root: Path, proposed="true_true"):
    raw = load_inputs(root)
    report = collect(raw, proposed)
    info = RunInfo(profile="default", data=data_summary(raw["manifest"], "manifest.json"),
                   figures=["recon_samples.png"], lpips_reason="no lpips")
    write_report(report, info, root / "reports")
    return report, (root / "reports" / "README.md").read_text()


def test_every_stage_lands_in_details_json_with_the_headline(tmp_path):
    write_inputs(tmp_path)
    build(tmp_path)
    m = json.loads((tmp_path / "reports/details.json").read_text())
    assert list(m)[0] == "headline"
    assert m["headline"] == {"recon_full_psnr": pytest.approx(19.2), "loc_rr_pf": 0.982,
                             "nav_success": pytest.approx(24 / 32), "loc_ms": 28.7}
    assert m["localization"]["rnr_map_pp_pf"] == {"e_dist": 0.131, "e_ori": 4.52, "rr": 0.982, "ms": 28.7,
                                                  "frames": 600}
    assert "note" not in m["localization"]["loc_nerf"] and m["localization"]["scenes"] == 6
    assert m["navigation"]["rnr_nav"]["laboratory"] == {"success": 0.85, "k": 17, "n": 20}
    assert m["navigation"]["rnr_map_optim"]["total"] == {"success": 0.25, "k": 8, "n": 32}
    assert m["bench"]["scaling"] == {"map_128": 28.7} and "device" not in m["bench"]
    assert m["stages"] == {"prepare_data": {"seconds": 320.5}, "train_autoencoder_true_true": {"seconds": 397.4},
                           "replay_jackal": {"seconds": 126.0}}  # replay.json's own time, under its stage
    assert m["recon"]["true_true"]["full"]["psnr"] == pytest.approx(19.2)


def test_headline_follows_the_proposed_variant(tmp_path):
    write_inputs(tmp_path)
    report, _ = build(tmp_path, proposed="false_true")
    assert report.metrics["headline"]["recon_full_psnr"] == pytest.approx(18.8)


def test_tables_show_ours_beside_the_paper(tmp_path):
    write_inputs(tmp_path)
    _, readme = build(tmp_path)
    tables = tmp_path / "reports/tables"
    loc_md = (tables / "localization.md").read_text()
    assert "| RNR-Map++ w/ PF | 0.131 (0.119) | 4.520 (4.117) | 98.2 (97.1) | 28.7 (33.8) |" in loc_md
    assert "| Loc-NeRF ¹ | 1.205 (1.472) |" in loc_md and "¹ Loc-NeRF: 100 particles at most" in loc_md
    assert "| RNR-Map | 0.412 (0.375) | 15.200 (14.671) | 86.1 (90.1) | 21.4 (–) |" in loc_md
    nav_md = (tables / "navigation.md").read_text()
    assert "| RNR-Nav (ours) | Laboratory | 85.0 (17/20) | 95.0 (19/20) | 41.2 (24.27 Hz) | 39.4 (25.38 Hz) |" in nav_md
    assert "| **Total** | **25.0 (8/32)** | 15.6 (5/32) |" in nav_md
    bench_md = (tables / "bench.md").read_text()
    assert "| 9.7 | 103.09 | 12.1 | 82.64 |" in bench_md and "| 65.3× | 69.2× |" in bench_md
    for name in ("localization", "navigation", "bench"):
        tex = (tables / f"{name}.tex").read_text()
        assert tex.startswith(r"\begin{tabular}") and r"\toprule" in tex and tex.rstrip().endswith(r"\end{tabular}")
    assert r"RNR-Map++ w/ PF & \textbf{0.131} & \textbf{4.520} & \textbf{98.2} & 28.7 \\" in \
        (tables / "localization.tex").read_text()
    assert r"& Total & {75.0 (24/32)} &" in (tables / "navigation.tex").read_text()
    # README: every table with the paper's numbers, the figure linked relatively, stage times, the data
    assert loc_md.splitlines()[2] in readme and "95.0 (19/20)" in readme and "19.20 (19.11)" in readme
    assert "![" in readme and "](figures/recon_samples.png)" in readme
    assert "| `train_autoencoder_true_true` | 397.4 |" in readme and "**843.9**" in readme
    assert "| test | synthetic | 1 | 198 | 2 invalid_pose |" in readme
    assert "LPIPS n/a: no lpips" in readme


def test_reading_follows_the_numbers(tmp_path):
    good, bad = tmp_path / "good", tmp_path / "bad"
    write_inputs(good)
    write_inputs(bad, **{"reports/localization.json": localization_json(rr_pf=0.803),
                         "reports/navigation.json": navigation_json(nav_k_lab=1)})
    _, readme_good = build(good)
    _, readme_bad = build(bad)
    claim = "RNR-Map++ w/ PF reaches the paper's RR"
    assert f"| {claim} | 97.1 % | 98.2 % | met |" in readme_good
    assert f"| {claim} | 97.1 % | 80.3 % | **missed** |" in readme_bad
    assert "its RR is 98.2 %, 1.1 points above the paper's 97.1 %" in readme_good
    assert "its RR is 80.3 %, 16.8 points below the paper's 97.1 %" in readme_bad
    assert "so ours is ahead by 50.0 points" in readme_good  # 24/32 against 8/32
    assert "so ours is behind by 0.0 points" not in readme_bad and "so ours is not ahead: a tie" in readme_bad
    assert "missed: " in readme_bad and claim in readme_bad.split("missed: ")[1].split("\n")[0]
    assert claim not in readme_good.split("### The paper's claims")[0]
    assert "Reconstruction: the proposed model, RNR-Map++ (weight + PE), renders the Full set at 19.20 dB PSNR, " \
           "0.09 dB above the paper's 19.11 dB" in readme_good


def test_claims_are_unknown_not_met_when_a_number_is_missing():
    loc = localization_json()["localization"]
    loc["rnr_map_pp_pf"]["rr"] = None
    raw = {"recon": recon_json(), "localization": {"localization": loc}, "navigation": navigation_json(),
           "bench": bench_json()}
    report = collect(raw, "true_true")
    status = {t.claim: t.met for t in targets(report.metrics)}
    assert status["RNR-Map++ w/ PF reaches the paper's RR"] is None
    assert status["Weight + PE renders best (Full PSNR)"] is True
    assert report.metrics["headline"]["loc_rr_pf"] is None


@pytest.mark.parametrize("name, stage", [("reports/localization.json", "eval_localization"),
                                         ("reports/navigation.json", "navigate"), ("reports/bench.json", "bench"),
                                         ("reports/recon.json", "recon_report"),
                                         ("reports/replay.json", "replay_jackal"),
                                         ("reports/real_bag.json", "replay_real_bag"),
                                         ("data/prepared/manifest.json", "prepare_data")])
def test_a_missing_input_names_the_file_and_its_stage(tmp_path, name, stage):
    write_inputs(tmp_path)
    (tmp_path / name).unlink()
    with pytest.raises(DataError, match=rf"{name} is missing: it is written by the `{stage}` stage"):
        load_inputs(tmp_path)


def test_the_stage_exits_2_and_names_the_missing_file(tmp_path):
    write_inputs(tmp_path)
    (tmp_path / "reports/navigation.json").unlink()
    (tmp_path / "params.yaml").write_text((REPO / "params.yaml").read_text())
    env = dict(os.environ, PYTHONPATH=str(REPO))
    proc = subprocess.run([sys.executable, "-m", "stages.report"], cwd=tmp_path, env=env, capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 2
    assert "report: error: reports/navigation.json is missing: it is written by the `navigate` stage" in proc.stderr


def test_the_stage_reports_the_profile_the_overrides_and_the_machine(tmp_path):
    write_inputs(tmp_path, **{f"reports/real/{r.scene}.json": real_json(r.scene) for r in Config().data.real})
    params = to_dict(Config())
    params["weight"] = False
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(params))
    shutil.copytree(REPO / "configs", tmp_path / "configs")
    env = dict(os.environ, PYTHONPATH=str(REPO))
    proc = subprocess.run([sys.executable, "-m", "stages.report"], cwd=tmp_path, env=env, capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "report: profile default; Full PSNR 18.80 dB, RR w/ PF 98.2 %, navigation success 75.0 %" in proc.stdout
    readme = (tmp_path / "reports/README.md").read_text()
    assert "**Profile:** `default + 1 override(s): weight`" in readme and "| `weight` | `True` | `False` |" in readme
    assert "Weight ✗, PE ✓" in readme and "torch " in readme and "logical cores" in readme
    assert json.loads((tmp_path / "reports/metrics.json").read_text())["headline"]["recon_full_psnr"] == \
        pytest.approx(18.8)
    assert "## Real scenes: Tables I and II" in readme and "### `hololens_office`" in readme  # data.real's scenes


@pytest.mark.parametrize("name, data, message", [
    ("reports/localization.json", {"localization": {**localization_json()["localization"], "rnr_map_pp_pf":
                                   {"e_dist": 0.1, "e_ori": 4.0, "rr": 97.1, "ms": 30.0}}},
     r"`localization.rnr_map_pp_pf.rr` = 97.1 is outside \[0.0, 1.0\]"),
    ("reports/localization.json", {"localization": {"loc_nerf": {}}}, "missing key `localization.loc_nerf.e_dist`"),
    ("reports/navigation.json", {"navigation": {**navigation_json()["navigation"], "rnr_nav":
                                 {"laboratory": {"k": 3, "n": 2}, "corridor": {"k": 1, "n": 2}, "loc_ms": 1.0}}},
     "`navigation.rnr_nav.laboratory` needs 0 <= k <= n"),
    ("reports/navigation.json", {"navigation": {**navigation_json()["navigation"], "rnr_map_optim":
                                 {**navigation_json()["navigation"]["rnr_map_optim"], "total": {"k": 9, "n": 32}}}},
     "is 9/32 but the environments sum to 8/32"),
    ("reports/bench.json", {"bench": {"f_reg_ms": 9.7}}, "missing key `bench.localization_pf_ms`"),
])
def test_bad_inputs_name_the_file_and_key(tmp_path, name, data, message):
    write_inputs(tmp_path, **{name: data})
    with pytest.raises(DataError, match=message) as err:
        collect(load_inputs(tmp_path), "true_true", paths={k: str(tmp_path / v[0]) for k, v in INPUTS.items()})
    assert name in str(err.value)


def test_render_from_a_metrics_dict_reproduces_the_stage_outputs(tmp_path):
    write_inputs(tmp_path)
    build(tmp_path)
    metrics = json.loads((tmp_path / "reports/details.json").read_text())
    out = tmp_path / "again"
    render_from_metrics(copy.deepcopy(metrics), out, info=RunInfo(profile="default"))
    assert json.loads((out / "details.json").read_text()) == metrics
    assert (out / "metrics.json").read_text() == (tmp_path / "reports/metrics.json").read_text()
    for name in ("localization.tex", "navigation.md", "navigation.tex", "bench.tex", "replay.md"):
        assert (out / "tables" / name).read_text() == (tmp_path / "reports/tables" / name).read_text()
    # notes and the device are not metrics: the re-rendered tables lack only those
    first = (tmp_path / "reports/tables/localization.md").read_text().replace(" ¹", "").splitlines()
    assert (out / "tables/localization.md").read_text().splitlines() == first[:-1]
    assert "cpu (2 threads)" not in (out / "tables/bench.md").read_text()
    # the stage's --from-metrics function, with a changed number
    metrics["localization"]["rnr_map_pp_pf"]["rr"] = 0.5
    (tmp_path / "m.json").write_text(json.dumps(metrics))
    render(tmp_path / "m.json", tmp_path / "third")
    assert "50.0 (97.1)" in (tmp_path / "third/tables/localization.md").read_text()
    with pytest.raises(DataError, match="missing section"):
        render_from_metrics({"recon": metrics["recon"]}, tmp_path / "x")
    # given the headline-only metrics.json, --from-metrics reads the details.json beside it; alone it says so
    render(tmp_path / "reports/metrics.json", tmp_path / "fourth")
    assert (tmp_path / "fourth/README.md").is_file()
    assert (tmp_path / "fourth/tables/localization.tex").read_text() == (out / "tables/localization.tex").read_text()
    headline_only = json.loads((tmp_path / "reports/metrics.json").read_text())
    with pytest.raises(DataError, match="headline-only metrics.json; render from the details.json"):
        render_from_metrics(headline_only, tmp_path / "x")


def test_profile_detection_and_param_diffs():
    defaults = to_dict(Config())
    assert detect_profile(defaults, {}).label == "default" and param_diffs(defaults) == []
    smoke_overlay = {"data": {"train": {"scenes": 2}}, "train_autoencoder": {"steps": 6, "rays": 128}}
    paper_overlay = {"data": {"train": {"scenes": 500}}, "model": {"renderer": {"layers": 8}}}
    overlays = {"smoke": smoke_overlay, "paper": paper_overlay}
    run = to_dict(from_dict(deep_merge(defaults, deep_merge(smoke_overlay, {"train_autoencoder": {"steps": 9},
                                                                            "weight": False}))))
    profile = detect_profile(run, overlays)
    assert profile.name == "smoke"
    assert profile.label == "smoke + 2 override(s): weight, train_autoencoder.steps"
    assert param_diffs(run) == [("weight", True, False), ("data.train.scenes", 24, 2),
                                ("train_autoencoder.steps", 600, 9), ("train_autoencoder.rays", 1024, 128)]
    paper = to_dict(from_dict(deep_merge(defaults, paper_overlay)))
    assert detect_profile(paper, overlays).label == "paper"


def test_real_overlays_are_detected():
    from rnr.reporting.environment import load_overlays

    overlays = load_overlays(REPO / "configs")
    assert {"smoke", "paper"} <= set(overlays)
    for name in ("smoke", "paper"):
        cfg = to_dict(from_dict(deep_merge(to_dict(Config()), overlays[name])))
        assert detect_profile(cfg, overlays).label == name


def test_the_occupancy_check_row_appears_when_navigation_json_has_it(tmp_path):
    nav = navigation_json()
    nav["navigation"]["rnr_nav_check"] = {"laboratory": {"k": 12, "n": 20}, "corridor": {"k": 3, "n": 12},
                                          "loc_ms": 55.0, "goal_ms": 12500.0}
    write_inputs(tmp_path, **{"reports/navigation.json": nav})
    report, readme = build(tmp_path)
    tables = tmp_path / "reports/tables"
    nav_md = (tables / "navigation.md").read_text()
    assert "| RNR-Nav + goal check (beyond the paper) | Laboratory | 60.0 (12/20) | – | 55.0 (18.18 Hz) | – |" \
        in nav_md
    assert "| **Total** | **46.9 (15/32)** | – |" in nav_md
    assert "Locating the goal image (once per episode, median): RNR-Nav + goal check (beyond the paper) 12.50 s." \
        in nav_md  # the only row that says how long it took
    tex = (tables / "navigation.tex").read_text()
    assert r"+ goal check" in tex and tex.count(r"\midrule") == 3
    assert "RNR-Nav + goal check" in readme and "15 of 32 episodes" in readme
    # without it the table keeps the paper's two methods
    write_inputs(tmp_path)
    build(tmp_path)
    assert "goal check" not in (tables / "navigation.md").read_text()


def test_the_cluster_read_out_row_appears_when_localization_json_has_it(tmp_path):
    loc = localization_json()
    loc["localization"]["rnr_map_pp_pf_cluster"] = {"e_dist": 0.101, "e_ori": 3.9, "rr": 0.99, "ms": 29.0}
    write_inputs(tmp_path, **{"reports/localization.json": loc})
    report, readme = build(tmp_path)
    tables = tmp_path / "reports/tables"
    md = (tables / "localization.md").read_text()
    assert ("| RNR-Map++ w/ PF, cluster read-out (beyond the paper) | 0.101 (–) | 3.900 (–) | 99.0 (–) | "
            "29.0 (–) |") in md
    tex = (tables / "localization.tex").read_text()
    assert r"RNR-Map++ w/ PF (cluster) & \textbf{0.101}" in tex and tex.count(r"\midrule") == 4
    assert "heaviest cluster" in readme and "RR 99.0 % (mean: 0.131 m, 98.2 %)" in readme
    write_inputs(tmp_path)
    build(tmp_path)
    assert "cluster" not in (tables / "localization.md").read_text()


def test_the_replayed_drives_land_in_metrics_and_the_readme(tmp_path):
    write_inputs(tmp_path)
    _, readme = build(tmp_path)
    m = json.loads((tmp_path / "reports/details.json").read_text())
    lab = m["replay"]["laboratory"]
    assert lab["localization_pf"] == {"e_dist": 3.78, "e_ori": 12.5, "rr": 0.237, "ms": 51.6, "frames": 300}
    assert lab["localization_nav"]["start_checks"] == 2 and lab["localization_nav"]["start_found_frame"] == 9
    assert lab["occupancy"] == {"obstacle_recall": 0.44, "free_precision": 0.896, "free_coverage": 0.964}
    table = (tmp_path / "reports/tables/replay.md").read_text()
    assert "| Laboratory | RNR-Map++ w/ PF | 3.780 | 12.5 | 23.7 | 51.6 | – |" in table
    assert "| Corridor | RNR-Nav + goal check (start check, depth on the occupancy map) | 0.150 | 12.5 | 90.0 | 51.6 " \
           "| found at frame 9 (2 check(s)) |" in table
    assert "| Laboratory | 0.440 | 0.896 | 0.964 |" in table
    assert "## Replay of the recorded Jackal drives" in readme and table in readme


def test_a_replay_without_the_rnr_nav_track_has_two_rows_and_bad_values_name_the_key(tmp_path):
    data = replay_json()
    for env in data["replay"].values():
        del env["localization_nav"]
    write_inputs(tmp_path, **{"reports/replay.json": data})
    build(tmp_path)
    table = (tmp_path / "reports/tables/replay.md").read_text()
    assert "RNR-Nav" not in table and table.count("| Laboratory |") == 3  # two tracks and the occupancy row
    data["replay"]["corridor"]["localization_pf"]["rr"] = 23.7
    write_inputs(tmp_path, **{"reports/replay.json": data})
    with pytest.raises(DataError, match=r"reports/replay.json: `replay.corridor.localization_pf.rr` = 23.7 is outside"):
        collect(load_inputs(tmp_path), "true_true")
    data["replay"]["corridor"]["localization_pf"]["rr"] = 0.2
    data["replay"]["corridor"]["localization_pf"]["start_checks"] = [{"frame": 0}]
    write_inputs(tmp_path, **{"reports/replay.json": data})
    with pytest.raises(DataError, match="start_checks` must be a list of events with a boolean `found`"):
        collect(load_inputs(tmp_path), "true_true")


def test_metrics_without_a_replay_still_render(tmp_path):
    write_inputs(tmp_path)
    build(tmp_path)
    metrics = json.loads((tmp_path / "reports/details.json").read_text())
    del metrics["replay"]
    render_from_metrics(metrics, tmp_path / "old", info=RunInfo(profile="default"))
    assert not (tmp_path / "old/tables/replay.md").exists()
    assert "Replay of the recorded" not in (tmp_path / "old/README.md").read_text()


def test_the_failures_headings_land_in_metrics_and_the_readme_and_bad_values_name_the_key(tmp_path):
    write_inputs(tmp_path)
    _, readme = build(tmp_path)
    m = json.loads((tmp_path / "reports/details.json").read_text())
    assert m["localization_failures"]["rnr_map"] == {"frames": 600, "failures": 83, "near_0": 0.3, "near_90": 0.4,
                                                     "near_180": 0.3, "residual_deg": 4.2}
    assert "| RNR-Map | 83 of 600 | 30 % | 40 % | 30 % | 4.2 |" in readme
    assert "| RNR-Map++ w/ PF | 0 of 600 | n/a | n/a | n/a | n/a |" in readme
    render_from_metrics(m, tmp_path / "again", info=RunInfo(profile="default"))
    assert "| RNR-Map | 83 of 600 | 30 % | 40 % | 30 % | 4.2 |" in (tmp_path / "again/README.md").read_text()
    data = localization_json()
    data["failure_headings"]["rnr_map"]["failures"] = 601
    write_inputs(tmp_path, **{"reports/localization.json": data})
    with pytest.raises(DataError, match=r"`failure_headings.rnr_map.failures` = 601 is outside"):
        collect(load_inputs(tmp_path), "true_true")
    del data["failure_headings"]
    write_inputs(tmp_path, **{"reports/localization.json": data})
    _, readme = build(tmp_path)
    assert "localization_failures" not in json.loads((tmp_path / "reports/details.json").read_text())
    assert "How the failed frames are wrong" not in readme


def test_the_paired_comparison_lands_in_metrics_and_the_readme_and_bad_values_name_the_key(tmp_path):
    write_inputs(tmp_path)
    _, readme = build(tmp_path)
    m = json.loads((tmp_path / "reports/details.json").read_text())
    assert m["localization_paired"]["rnr_map_pp_vs_rnr_map"]["only_b"] == 45
    row = "| RNR-Map | 86.1 → 90.2 % | 20 / 45 frames | 0.003 | -0.074 m | 350 of 600 frames | 1.2e-05 |"
    assert row in readme
    render_from_metrics(m, tmp_path / "again", info=RunInfo(profile="default"))
    assert row in (tmp_path / "again/README.md").read_text()
    data = localization_json()
    data["paired"]["rnr_map_pp_vs_rnr_map"]["rr_p"] = 1.5
    write_inputs(tmp_path, **{"reports/localization.json": data})
    with pytest.raises(DataError, match=r"`paired.rnr_map_pp_vs_rnr_map.rr_p` = 1.5 is outside"):
        collect(load_inputs(tmp_path), "true_true")
    del data["paired"]["rnr_map_pp_vs_rnr_map"]["b_closer"]
    data["paired"]["rnr_map_pp_vs_rnr_map"]["rr_p"] = 0.5
    write_inputs(tmp_path, **{"reports/localization.json": data})
    with pytest.raises(DataError, match=r"missing key `paired.rnr_map_pp_vs_rnr_map.b_closer`"):
        collect(load_inputs(tmp_path), "true_true")


def breakdown_entry(**changes):
    entry = {"frames": 240, "e_dist": 0.136, "e_dist_median": 0.092, "rr": 0.967, "failures": 8,
             "e_dist_localized": 0.1, "failure_share_of_error": 0.3, "start_up_failures": 5,
             "start_up_share_of_error": 0.2, "e_dist_after_start_up": 0.11, "rr_after_start_up": 0.987,
             "lost_failures": 3, "lost_runs": 1, "longest_run": 4, "confident_failures": 2,
             "scenes": {"s": {"frames": 40}}}
    return entry | changes


def test_the_error_breakdown_lands_in_metrics_and_the_readme_and_bad_values_name_the_key(tmp_path):
    data = localization_json()
    data["error_breakdown"] = {"rnr_map_pp_pf": breakdown_entry(), "rnr_map": breakdown_entry(confident_failures=None),
                               "loc_nerf": breakdown_entry()}
    write_inputs(tmp_path, **{"reports/localization.json": data})
    _, readme = build(tmp_path)
    m = json.loads((tmp_path / "reports/details.json").read_text())
    assert list(m["localization_breakdown"]) == ["rnr_map", "rnr_map_pp_pf"]  # Table II's order; no Loc-NeRF
    assert "scenes" not in m["localization_breakdown"]["rnr_map"]
    row = "| RNR-Map++ w/ PF | 8 of 240 | 0.100 | 30 % | 5 / 20 % | 0.110 / 98.7 | 3 (1) | 4 | 2 |"
    assert "Where the distance error comes from" in readme and row in readme
    assert "| RNR-Map | 8 of 240 |" in readme and readme.count("| 4 | – |") == 1
    render_from_metrics(m, tmp_path / "again", info=RunInfo(profile="default"))
    assert row in (tmp_path / "again/README.md").read_text()
    data["error_breakdown"]["rnr_map"]["lost_failures"] = 2
    write_inputs(tmp_path, **{"reports/localization.json": data})
    with pytest.raises(DataError, match=r"error_breakdown.rnr_map.*must add up to the 8 failures"):
        collect(load_inputs(tmp_path), "true_true")
    data["error_breakdown"]["rnr_map"] = breakdown_entry(rr=1.2)
    write_inputs(tmp_path, **{"reports/localization.json": data})
    with pytest.raises(DataError, match=r"`error_breakdown.rnr_map.rr` = 1.2 is outside"):
        collect(load_inputs(tmp_path), "true_true")
    del data["error_breakdown"]
    write_inputs(tmp_path, **{"reports/localization.json": data})
    _, readme = build(tmp_path)
    assert "localization_breakdown" not in json.loads((tmp_path / "reports/details.json").read_text())
    assert "Where the distance error comes from" not in readme


# --------------------------------------------------------------------------- metrics.json: the headline only


def _flat(data, prefix=""):
    out = {}
    for k, v in data.items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def test_metrics_json_holds_the_headline_numbers_only_under_the_details_keys(tmp_path):
    loc = localization_json()
    loc["localization"]["rnr_map_pp_pf_cluster"] = {"e_dist": 0.101, "e_ori": 3.9, "rr": 0.99, "ms": 29.0}
    write_inputs(tmp_path, **{"reports/localization.json": loc})
    build(tmp_path)
    metrics = _flat(json.loads((tmp_path / "reports/metrics.json").read_text()))
    details = _flat(json.loads((tmp_path / "reports/details.json").read_text()))
    assert 40 <= len(metrics) <= 80 < len(details)
    assert all(details[k] == v for k, v in metrics.items())  # the same numbers under the same keys
    groups = {}
    for key in metrics:
        groups.setdefault(key.split(".")[0], set()).add(key.split(".", 1)[1])
    assert groups["headline"] == {"recon_full_psnr", "loc_rr_pf", "nav_success", "loc_ms"}
    assert groups["recon"] == {f"{t}.full.{m}" for t in VARIANT_ORDER for m in ("psnr", "ssim")}
    assert groups["localization"] == {f"{m}.{k}" for m in ("loc_nerf", "rnr_map", "rnr_map_pf", "rnr_map_pp",
                                                              "rnr_map_pp_pf", "rnr_map_pp_pf_cluster")
                                      for k in ("e_dist", "e_ori", "rr", "ms")}
    assert groups["navigation"] == {f"{m}.{e}" for m in ("rnr_nav", "rnr_map_optim")
                                    for e in ("laboratory.success", "corridor.success", "total.success", "loc_ms")}
    assert groups["bench"] == {"f_reg_ms", "localization_pf_ms", "loc_nerf_ratio", "optim_ratio"}
    assert groups["replay"] == {f"{e}.{t}.rr" for e in ("laboratory", "corridor")
                                for t in ("localization_pf", "localization_correlation", "localization_nav")}
    assert groups["real_bag"] == {f"{m}.{k}" for m in ("rnr_map", "rnr_map_pf", "rnr_map_pp", "rnr_map_pp_pf")
                                  for k in ("rr", "e_dist", "e_ori")}
    assert set(groups) == {"headline", "recon", "localization", "navigation", "bench", "replay", "real_bag"}


def _dvc_stages():
    return yaml.safe_load((REPO / "dvc.yaml").read_text())["stages"]


def _expand(name, stage):
    """(item name, {placeholder: value}) of every item of a matrix / foreach stage of dvc.yaml."""
    if "matrix" in stage:
        return [(f"{name}_{str(w).lower()}_{str(p).lower()}", {"${item.weight}": str(w).lower(),
                                                             "${item.pe}": str(p).lower()})
                for w in stage["matrix"]["weight"] for p in stage["matrix"]["pe"]]
    if "foreach" in stage and stage["foreach"] == "${data.real}":  # one stage per real scene, named as a group
        return [(name, {"${item.root}": real["root"], "${item.scene}": real["scene"]}) for real in _real_scenes()]
    if "foreach" in stage:
        return [(f"{name}_{key}", {"${key}": key}) for key in stage["foreach"]]
    return [(name, {})]


def _real_scenes():
    return yaml.safe_load((REPO / "params.yaml").read_text())["data"]["real"]


def _declared(kind):
    """Every path of dvc.yaml's ``kind`` (outs / metrics / plots) entries, items expanded, with its options."""
    out = {}
    for name, stage in _dvc_stages().items():
        body = stage.get("do", stage)
        for _, subst in _expand(name, stage):
            for entry in body.get(kind, []):
                path, opts = next(iter(entry.items())) if isinstance(entry, dict) else (entry, {})
                for k, v in subst.items():
                    path = path.replace(k, v)
                out[path] = opts or {}
    return out


def test_dvc_yaml_declares_the_headline_as_its_only_metrics_and_every_report_json_as_an_uncached_out():
    assert set(_declared("metrics")) == {"reports/metrics.json"}
    outs = _declared("outs")
    jsons = [p for p in outs if p.startswith("reports/") and p.endswith(".json")]
    assert "reports/details.json" in jsons and "reports/localization.json" in jsons
    assert "reports/stages/train_autoencoder_true_true.json" in jsons and len(jsons) >= 20
    assert all(outs[p].get("cache") is False for p in outs if p.startswith("reports/"))


def test_the_pipeline_stages_and_figures_the_report_knows_are_dvc_yamls():
    from rnr.reporting.real_table import real_figure_captions
    from rnr.reporting.report import PIPELINE_STAGES, figure_captions

    names = dict.fromkeys(item for name, stage in _dvc_stages().items() for item, _ in _expand(name, stage))
    assert sorted(PIPELINE_STAGES) == sorted(names)
    pngs = {Path(p).stem for p in _declared("plots") if p.startswith("reports/figures/") and p.endswith(".png")}
    assert set(figure_captions()) | set(real_figure_captions([r["scene"] for r in _real_scenes()])) == pngs


# --------------------------------------------------------------------------- the README


def test_stage_times_list_every_stage_that_reports_one_and_name_those_that_do_not(tmp_path):
    loc, nav, bench = localization_json(), navigation_json(), bench_json()
    loc["seconds"], nav["seconds"], bench["seconds"] = 262.7, 1410.5, 220.6
    runs = {"runs": [{"kind": "laboratory", "seconds": 3.25}, {"kind": "corridor", "seconds": 1.25}]}
    write_inputs(tmp_path, **{"reports/localization.json": loc, "reports/navigation.json": nav,
                              "reports/bench.json": bench, "reports/stages/record_jackal.json": runs,
                              "reports/stages/train_localizer_proposed.json": {"seconds": 60.0}})
    report, readme = build(tmp_path)
    times = readme.split("## Stage times")[1]
    rows = [line.split("|")[1].strip(" `") for line in times.splitlines() if line.startswith("| `")]
    assert rows == ["prepare_data", "train_autoencoder_true_true", "train_localizer_proposed", "eval_localization",
                    "record_jackal", "replay_jackal", "navigate", "bench"]  # the pipeline's order
    assert "| `record_jackal` | 4.5 |" in times and "sum of its drives' recording times" in times
    total = 320.5 + 397.4 + 60.0 + 262.7 + 4.5 + 126.0 + 1410.5 + 220.6
    assert f"| **sum** | **{total:.1f}** |" in times
    assert ("Stages that report no time: `check_params`, `resize`, `train_autoencoder_false_false`, "
            "`train_autoencoder_true_false`, "
            "`train_autoencoder_false_true`, `build_maps_*`, `eval_recon_*`, `recon_report`, "
            "`train_localizer_rnr_map`, `eval_real`, `record_real_bag`, `replay_real_bag` (and this report stage).") \
        in times
    assert report.metrics["stages"]["navigate"] == {"seconds": 1410.5}


def test_the_readme_embeds_only_the_figures_of_the_pipelines_stages_with_their_own_captions(tmp_path):
    from rnr.reporting.report import figures_in

    write_inputs(tmp_path)
    figures = tmp_path / "reports/figures"
    figures.mkdir(parents=True)
    for stem in ("loss_true_true", "loss_localizer_proposed", "loss_localizer_rnr_map", "recon_samples",
                 "recon_fixture", "recon_steps", "bench_scaling"):  # two written by scripts/, not by a stage
        (figures / f"{stem}.png").write_bytes(b"\x89PNG")
    names = figures_in(tmp_path / "reports")
    assert names == ["loss_true_true.png", "recon_samples.png", "loss_localizer_rnr_map.png",
                     "loss_localizer_proposed.png", "bench_scaling.png"]
    raw = load_inputs(tmp_path)
    report = collect(raw, "false_true")
    write_report(report, RunInfo(figures=names + ["recon_fixture.png"]), tmp_path / "reports")
    readme = (tmp_path / "reports/README.md").read_text()
    assert "recon_fixture" not in readme and "recon_steps" not in readme
    assert "**Autoencoder training loss, variant `true_true` (weight_pe): RNR-Map++ (weight + PE)**" in readme
    assert "**Localizer training loss and top-1 accuracy: RNR-Map++, the proposed model (F_k, F_q, F_E on the frozen " \
           "`false_true` encoder, weighted rotation)**" in readme
    assert "](figures/loss_localizer_rnr_map.png)" in readme
    assert "Autoencoder training loss, variant localizer" not in readme
    assert readme.index("loss_localizer_proposed.png") < readme.index("bench_scaling.png")


def test_ties_read_as_ties_at_the_printed_precision(tmp_path):
    loc = localization_json()
    loc["localization"]["rnr_map_pf"]["e_dist"] = 1.6651
    loc["localization"]["rnr_map_pp_pf"]["e_dist"] = 1.6649
    write_inputs(tmp_path, **{"reports/localization.json": loc})
    report, readme = build(tmp_path)
    assert "RNR-Map++ is as accurate as RNR-Map (1.665 vs 1.665 m;" in readme
    assert "less accurate" not in readme and "more accurate than RNR-Map (1.665" not in readme
    status = {t.claim: t for t in targets(report.metrics)}
    claim = status["RNR-Map++ localizes more accurately than RNR-Map (e_dist, without / with PF)"]
    assert claim.met is False and "with PF: -0.000 m is under half the paper's -0.037 m" in claim.why
    assert f"the paper's claim is missed here ({claim.why})" in readme


def test_the_loc_nerf_speed_ratio_of_the_prose_is_the_timing_tables(tmp_path):
    loc, bench = localization_json(), bench_json()
    loc["localization"]["loc_nerf"]["ms"] = 2.9  # Table II's times would give 0.1x
    bench["bench"]["loc_nerf_ratio"] = 0.3
    write_inputs(tmp_path, **{"reports/localization.json": loc, "reports/bench.json": bench})
    _, readme = build(tmp_path)
    assert "it takes 0.3× our time (paper: 69.2×)" in readme
    assert "0.1×" not in readme
    assert "| Loc-NeRF time / ours (w/ PF) | 0.3× | 69.2× |" in readme
    assert "| Loc-NeRF is slower than RNR-Map++ w/ PF (time ratio, same frame) | 69.2× | 0.3× | **missed** |" in readme
    assert "0.3× goes the other way from the paper's 69.2×" in readme


def _recon_with(psnr):
    results = {tag: {"seen": {"psnr": v, "ssim": 0.6}, "full": {"psnr": v, "ssim": 0.6, "map_gain_db": 1.0}}
               for tag, v in psnr.items()}
    return recon_metrics(results)


@pytest.mark.parametrize("psnr, met, prose", [
    # PE: +0.90 dB without the weighted map, -0.52 with it (the mean, +0.19 dB, "raised" Full PSNR before)
    ({"false_false": 18.0, "true_false": 19.02, "false_true": 18.9, "true_true": 18.5}, False,
     "PE changes Full PSNR by +0.90 dB / -0.52 dB (without the weighted map / with it; paper: +2.65 dB / +2.50 dB): "
     "the paper's claim is missed here (without the weighted map: +0.90 dB is under half the paper's +2.65 dB; "
     "with it: -0.52 dB goes the other way from the paper's +2.50 dB)"),
    # both gains of the paper's sign and over half its size
    ({"false_false": 16.0, "true_false": 16.2, "false_true": 18.0, "true_true": 18.4}, True,
     "PE raises Full PSNR by +2.00 dB / +2.20 dB (without the weighted map / with it; paper: +2.65 dB / +2.50 dB);"),
])
def test_the_prose_and_the_claims_table_agree_on_the_pe_gain(tmp_path, psnr, met, prose):
    write_inputs(tmp_path, **{"reports/recon.json": _recon_with(psnr)})
    report, readme = build(tmp_path)
    claim = "PE raises Full PSNR (without / with the weighted map)"
    assert {t.claim: t.met for t in targets(report.metrics)}[claim] is met
    assert prose in readme
    row = next(line for line in readme.splitlines() if line.startswith(f"| {claim} | +2.65 dB / +2.50 dB |"))
    assert row.endswith("| met |" if met else "| **missed** |")
    assert ("missed: " + claim in readme) is not met
    assert "counts as met only when our effect has the paper's sign and at least half its size" in readme


def test_relative_claims_need_the_papers_sign_and_half_its_size():
    from rnr.reporting.reading import order, relative_met

    assert relative_met(0.19, 2.65) is False and relative_met(1.33, 2.65) is True and relative_met(1.32, 2.65) is False
    assert relative_met(-1.5, 2.0) is False and relative_met(0.0, 2.0) is False and relative_met(None, 2.0) is None
    assert relative_met(-0.05, -0.082) is True and relative_met(-0.04, -0.082) is False
    assert relative_met(8.4, 69.2, log=True) is True and relative_met(8.2, 69.2, log=True) is False  # sqrt = 8.32
    assert relative_met(0.3, 69.2, log=True) is False
    assert order(1.6651, 1.6649, 3) == 0 and order(1.6656, 1.6649, 3) == 1 and order(None, 1.0, 3) is None
    assert order(-0.0001, 0.0, 3) == 0 and order(0.97051, 0.971, 1, 100.0) == 0


def _with_common_frames():
    """localization.json as eval_localization writes it now: the map_centre row and the common frames, on which
    the filter's RR (93.3 %) is below its full-sequence RR (98.2 %) and Loc-NeRF ran on those frames only."""
    loc = localization_json()
    loc["localization"]["map_centre"] = {"e_dist": 2.1, "e_ori": None, "rr": 0.05, "ms": None, "note": "no image"}

    def row(e_dist, rr, frames_run=600, e_ori=5.0, ms=30.0):
        return {"e_dist": e_dist, "e_ori": e_ori, "rr": rr, "ms": ms, "frames": 300, "frames_run": frames_run}

    loc["common_frames"] = {
        "frame_set": "the first 50 frames of each of the 6 test scenes' evaluation sequences (frame stride 5)",
        "frames": 300, "sequence_frames": 600,
        "methods": {"rnr_map": row(0.5, 0.8), "rnr_map_pf": row(0.2, 0.93), "rnr_map_pp": row(0.4, 0.85),
                    "rnr_map_pp_pf": row(0.19, 0.933), "loc_nerf": row(1.205, 0.517, 300, 38.9, 1873.0),
                    "rnr_map_optim": row(0.41, 0.78, 300), "map_centre": row(2.2, 0.04, e_ori=None, ms=None)}}
    nav = navigation_json()
    nav["navigation"]["map_centre"] = {"laboratory": {"k": 4, "n": 20}, "corridor": {"k": 3, "n": 12},
                                       "total": {"k": 7, "n": 32}, "loc_ms": None, "goal_ms": None}
    nav["goal_check_tuning"] = {"table": {"data_seed": 0, "episodes": {"laboratory": 20, "corridor": 12}},
                                "tuned_on": {"data_seed": 0, "episodes": {"laboratory": 20, "corridor": 12}},
                                "same_episodes": True, "record": "docs/studies/goal-check-search.md"}
    return {"reports/localization.json": loc, "reports/navigation.json": nav}


def test_every_compared_number_shares_its_frames_and_the_report_says_which_episodes_tuned_the_goal_check(tmp_path):
    write_inputs(tmp_path, **_with_common_frames())
    report, readme = build(tmp_path)
    # Table II: the full sequences beside the frames every method ran on, named in the header and the caption
    assert "| Method | full sequences (600 frames): e_dist (m) ↓ |" in readme
    assert "| on the 300 frames every method ran on: e_dist (m) ↓ | e_ori (°) ↓ | RR (%) ↑ |" in readme
    assert "| RNR-Map++ w/ PF | 0.131 (0.119) | 4.520 (4.117) | 98.2 (97.1) | 28.7 (33.8) | 34.84 (29.59) | 0.190 | " \
           "5.000 | 93.3 |" in readme
    assert "| Loc-NeRF ¹ | – (1.472) | – (44.738) | – (44.3) | 1873.0 (2340.0) |" in readme
    assert "the first 50 frames of each of the 6 test scenes' evaluation sequences (frame stride 5)" in readme
    # Loc-NeRF's RR is compared with the filter's on the frames both ran on (93.3 %, not 98.2 %)
    claim = {t.key: t for t in targets(report.metrics)}["loc_nerf_rr"]
    assert claim.claim == "Loc-NeRF is less robust than RNR-Map++ w/ PF (RR, on the 300 frames every method ran on)"
    assert claim.ours == "51.7 % vs 93.3 %" and claim.met is True
    assert "on the 300 frames every method ran on, Loc-NeRF reaches RR 51.7 % (paper: 44.3 %), below ours (93.3 %)" \
        in readme
    # Table III: the trivial baseline's row and prose, and which episodes the goal check was tuned on
    assert "| Map centre's landmark (no image; trivial baseline) | Laboratory | 20.0 (4/20) |" in readme
    assert ("An agent that ignores the goal image and stops at the landmark nearest the map's centre would reach 7 "
            "of 32 (21.9 %): RNR-Nav is above it, RNR-Map w/ Optim. above it") in readme
    nav_section = readme[readme.index("## Table III"):readme.index("## Replay")]
    assert "These are the same 32 episodes: RNR-Nav + goal check is scored on the episodes it was tuned on" \
        in nav_section
    metrics = _flat(json.loads((tmp_path / "reports/metrics.json").read_text()))
    assert {k for k in metrics if k.startswith("navigation.map_centre")} == {
        f"navigation.map_centre.{e}.success" for e in ("laboratory", "corridor", "total")}
    assert metrics["navigation.map_centre.total.success"] == 7 / 32
    assert not any("common" in k for k in metrics) and len(metrics) <= 80
    details = json.loads((tmp_path / "reports/details.json").read_text())
    assert details["localization_common"]["methods"]["rnr_map_pp_pf"]["rr"] == 0.933
    assert details["navigation_tuning"]["same_episodes"] is True
    # the details alone give the same tables back
    out = tmp_path / "again"
    render_from_metrics(copy.deepcopy(details), out, info=RunInfo(profile="default"))
    assert json.loads((out / "details.json").read_text()) == details
    for name in ("localization.tex", "navigation.md", "navigation.tex"):
        assert (out / "tables" / name).read_text() == (tmp_path / "reports/tables" / name).read_text()
