"""The real scenes in the report (rnr/reporting/real_table.py): each scene's file checked, its headline in
metrics.json under the keys the issue names, its Tables I and II and figures in the README."""

import copy
import json

import pytest

from rnr.errors import DataError
from rnr.reporting.real_table import real_figure_captions, real_headline, real_markdown, real_scene_metrics
from rnr.reporting.recon_table import VARIANT_ORDER, recon_metrics
from rnr.reporting.report import RunInfo, collect, headline_metrics, load_inputs, render_from_metrics, write_report
from tests.real_scenes import CORRELATION, real_json
from tests.reporting.test_report import bench_json, localization_json, manifest_json, navigation_json, write_inputs


def raw_inputs(real):
    return {"recon": {"recon": recon_metrics({t: {"seen": {"psnr": 18.0, "ssim": 0.6},
                                                  "full": {"psnr": 18.0, "ssim": 0.6, "map_gain_db": 1.0}}
                                              for t in VARIANT_ORDER})["recon"]},
            "localization": localization_json(), "navigation": navigation_json(), "bench": bench_json(),
            "manifest": manifest_json(), "stages": {}, "real": real}


def _flat(data, prefix=""):
    out = {}
    for k, v in data.items():
        key = f"{prefix}.{k}" if prefix else k
        out.update(_flat(v, key) if isinstance(v, dict) else {key: v})
    return out


def test_metrics_json_holds_each_real_scenes_table_one_and_two_under_the_issues_keys():
    report = collect(raw_inputs({"scene_a": real_json("scene_a"), "scene_b": real_json("scene_b", 14.0)}),
                     "true_true")
    flat = {k: v for k, v in _flat(headline_metrics(report.metrics)).items() if k.startswith("real.")}
    expected = set()
    for scene in ("scene_a", "scene_b"):
        expected |= {f"real.{scene}.recon.{t}.full.{m}" for t in VARIANT_ORDER
                     for m in ("psnr", "ssim", "psnr_over_oracle", "depth_abs_m")}
        expected |= {f"real.{scene}.recon.oracle.full.psnr"}
        expected |= {f"real.{scene}.localization.{m}.{k}" for m in CORRELATION for k in ("e_dist", "e_ori", "rr", "ms")}
        expected |= {f"real.{scene}.localization.map_centre.{k}" for k in ("e_dist", "rr")}
    assert set(flat) == expected
    assert flat["real.scene_b.recon.true_true.full.psnr"] == pytest.approx(14.9)
    assert flat["real.scene_a.recon.oracle.full.psnr"] == 12.5
    assert flat["real.scene_a.localization.map_centre.e_dist"] == 2.2
    assert report.metrics["stages"]["eval_real"] == {"seconds": 85.0}  # the sum over the scenes


def test_a_measure_that_could_not_be_taken_is_left_out_of_the_headline():
    data = real_json()
    data["recon"]["true_true"]["full"]["depth_abs_m"] = None  # no valid sensor depth on the Full frames
    head = real_headline({"scene_a": real_scene_metrics(data, "f.json")})
    assert "depth_abs_m" not in head["scene_a"]["recon"]["true_true"]["full"]
    assert "depth_abs_m" in head["scene_a"]["recon"]["false_false"]["full"]


@pytest.mark.parametrize("change, message", [
    (lambda d: d["recon"].pop("oracle"), r"f\.json: missing key `real\.recon\.oracle`"),
    (lambda d: d["recon"]["true_false"]["full"].pop("psnr"), r"missing key `real\.recon\.true_false\.full\.psnr`"),
    (lambda d: d["localization"].pop("map_centre"), r"missing key `real\.localization\.map_centre`"),
    (lambda d: d["localization"]["rnr_map"].update(e_ori=None), r"`real\.localization\.rnr_map\.e_ori` must be a fin"),
    (lambda d: d["localization"]["rnr_map_pp_pf"].update(rr=1.5), r"`real\.localization\.rnr_map_pp_pf\.rr` = 1\.5"),
    (lambda d: d.update(frames=0), r"`real\.frames` = 0 is outside"),
    (lambda d: d.update(skipped=3), r"`skipped` must say why"),
])
def test_a_bad_real_scene_file_names_the_file_and_key(change, message):
    data = real_json()
    change(data)
    with pytest.raises(DataError, match=message):
        real_scene_metrics(data, "f.json")


def test_the_checked_numbers_check_again_unchanged():
    checked = real_scene_metrics(real_json(), "f.json")
    assert real_scene_metrics(copy.deepcopy(checked), "details.json") == checked
    assert checked["localization"]["map_centre"]["e_ori"] is None and checked["full_stride"] == 6
    assert real_scene_metrics({"scene": "s", "skipped": "no valid frame"}, "f.json") == {"skipped": "no valid frame"}


def test_the_readme_section_has_each_scenes_tables_figures_and_the_skipped_ones():
    real = {"scene_a": real_scene_metrics(real_json(), "a.json"), "scene_b": {"skipped": "estimate_floor: only 0"}}
    md = real_markdown(real, ["real_scene_a.png", "real_scene_a_tracks.png", "loss_true_true.png"], "off")
    assert md.startswith("1 of 2 real scenes of `data.real` evaluated") and "1 skipped" in md and "`scene_b`" in md
    section = md.split("### `scene_a`")[1].split("### `scene_b`")[0]
    assert "| ✗ | ✗ | 13.00 | 0.400 | n/a | 13.00 | 0.400 | n/a |" in section  # Table I's columns, ours only
    assert "| RNR-Map++ (weight + PE) | +1.40 | +1.40 | 0.500 | 0.500 | 0.300 |" in section  # oracle, depth
    assert "every 6th frame of the scene" in section
    assert "| RNR-Map w/ PF | 2.000 | 21.000 | 25.0 | 12.0 |" in section
    assert "| Map centre (no image) | 2.200 | n/a | 10.0 | n/a |" in section
    assert "](figures/real_scene_a.png)" in section and "](figures/real_scene_a_tracks.png)" in section
    assert "loss_true_true" not in md
    assert "Skipped (`data.skip_bad_frames: true`): estimate_floor: only 0" in md.split("### `scene_b`")[1]


def test_the_report_reads_the_real_scenes_it_is_given_and_renders_them_again_from_details(tmp_path):
    write_inputs(tmp_path, **{"reports/real/scene_a.json": real_json()})
    with pytest.raises(DataError, match=r"reports/real/scene_b\.json is missing: it is written by the `eval_real`"):
        load_inputs(tmp_path, ["scene_a", "scene_b"])
    raw = load_inputs(tmp_path, ["scene_a"])
    report = collect(raw, "true_true")
    write_report(report, RunInfo(figures=["real_scene_a.png"]), tmp_path / "reports")
    readme = (tmp_path / "reports/README.md").read_text()
    assert "## Real scenes: Tables I and II" in readme and "](figures/real_scene_a.png)" in readme
    assert json.loads((tmp_path / "reports/metrics.json").read_text())["real"]["scene_a"]["recon"]["oracle"] == \
        {"full": {"psnr": 12.5}}
    details = json.loads((tmp_path / "reports/details.json").read_text())
    again = render_from_metrics(details, tmp_path / "again", info=RunInfo(figures=["real_scene_a.png"]))
    assert again.metrics["real"] == report.metrics["real"]
    def section(text):
        return text.split("## Real scenes")[1].split("\n## ")[0]

    assert section((tmp_path / "again/README.md").read_text()) == section(readme)
    assert "real" not in collect(load_inputs(tmp_path), "true_true").metrics  # no scenes given, none read


def test_every_real_scene_has_a_renders_and_a_tracks_figure_caption():
    captions = real_figure_captions(["a", "b"])
    assert list(captions) == ["real_a", "real_a_tracks", "real_b", "real_b_tracks"]
    assert "sensor's depth" in captions["real_a"] and "oracle" in captions["real_a"]
