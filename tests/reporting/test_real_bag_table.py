"""The real robot log in the report: checked numbers, metrics.json's real_bag.<method>.<rr|e_dist|e_ori>, the
README's section and table, the RR bar in the claims table, and a render from details.json."""

from __future__ import annotations

import json

import pytest

from rnr.errors import DataError
from rnr.reporting.real_bag_table import real_bag_markdown, real_bag_metrics
from rnr.reporting.report import render_from_metrics
from tests.reporting.test_report import build, real_bag_json, write_inputs


def test_the_numbers_are_checked_and_bad_ones_name_the_key():
    m = real_bag_metrics(real_bag_json(), "real_bag.json")
    assert m["rnr_map_pp_pf"] == {"e_dist": 0.21, "e_ori": 8.5, "rr": 0.93, "ms": 31.0, "frames": 261}
    assert m["log"] == {"frames": 373, "mapping_frames": 112, "map_frames": 11, "localized_frames": 261,
                        "odometry_alone": {"e_dist": 0.62, "rr": 0.45}}
    bad = real_bag_json()
    bad["real_bag"]["rnr_map_pf"]["rr"] = 88.0
    with pytest.raises(DataError, match=r"real_bag.json: `real_bag.rnr_map_pf.rr` = 88.0 is outside"):
        real_bag_metrics(bad, "real_bag.json")
    del bad["real_bag"]["rnr_map"]
    with pytest.raises(DataError, match=r"missing key `real_bag.rnr_map`"):
        real_bag_metrics(bad, "real_bag.json")


def test_the_table_has_a_row_per_method_and_says_what_was_mapped():
    text = real_bag_markdown(real_bag_metrics(real_bag_json(), "real_bag.json"))
    assert "| RNR-Map++ w/ PF | 0.210 | 8.5 | 93.0 | 31.0 |" in text and "| RNR-Map | 0.900 |" in text
    assert "373 frames: 112 mapping (11 of them in the maps), 261 localized" in text
    assert "within the RR radius on 45.0 %" in text and "RR ≥ 90 %" in text


@pytest.mark.parametrize("rr, verdict", [(0.93, "met"), (0.85, "**missed**")])
def test_metrics_json_the_readme_and_the_claims_carry_the_real_log(tmp_path, rr, verdict):
    write_inputs(tmp_path, **{"reports/real_bag.json": real_bag_json(rr)})
    _, readme = build(tmp_path)
    metrics = json.loads((tmp_path / "reports/metrics.json").read_text())
    assert metrics["real_bag"]["rnr_map_pp_pf"] == {"rr": rr, "e_dist": 0.21, "e_ori": 8.5}
    assert set(metrics["real_bag"]) == {"rnr_map", "rnr_map_pf", "rnr_map_pp", "rnr_map_pp_pf"}
    assert "## A real robot's log (ROS 2 bag)" in readme
    table = (tmp_path / "reports/tables/real_bag.md").read_text()
    assert table in readme
    claim = next(line for line in readme.splitlines() if line.startswith("| RNR-Map++ w/ PF localizes along a real"))
    assert f"| {100 * rr:.1f} % | {verdict} |" in claim


def test_a_render_from_details_json_keeps_the_real_log(tmp_path):
    write_inputs(tmp_path)
    build(tmp_path)
    details = json.loads((tmp_path / "reports/details.json").read_text())
    assert details["real_bag"]["log"]["localized_frames"] == 261
    render_from_metrics(details, tmp_path / "again")
    assert (tmp_path / "again/tables/real_bag.md").read_text() == (tmp_path / "reports/tables/real_bag.md").read_text()
