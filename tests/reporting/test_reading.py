"""The claims table's tolerance: a relative claim is met only with the paper's sign and at least half its size,
whichever claim it is, and Loc-NeRF's RR is compared with the filter's on the frames both ran on."""

import copy

import pytest

from rnr.reporting.reading import RELATIVE_NOTE, targets, targets_markdown
from rnr.reporting.report import collect, load_inputs
from tests.reporting.test_report import _with_common_frames, navigation_json, write_inputs


def claims(tmp_path, **files):
    write_inputs(tmp_path, **files)
    return {t.key: t for t in targets(collect(load_inputs(tmp_path), "true_true").metrics)}


def nav(k_nav, k_optim):
    data = navigation_json()
    data["navigation"]["rnr_nav"].update(laboratory={"k": k_nav, "n": 20}, corridor={"k": 0, "n": 12})
    data["navigation"]["rnr_map_optim"].update(laboratory={"k": k_optim, "n": 20}, corridor={"k": 0, "n": 12},
                                               total={"k": k_optim, "n": 32})
    return data


@pytest.mark.parametrize("k_nav, k_optim, met, why", [
    (20, 10, False, "+31.2 points is under half the paper's +68.8 points"),  # the paper's sign, under half its size
    (20, 9, True, ""),                                                       # +34.4: at least half of +68.8
    (10, 11, False, "-3.1 points goes the other way from the paper's +68.8 points"),
    (10, 10, False, "+0.0 points is no change against the paper's +68.8 points"),
])
def test_the_navigation_margin_needs_the_papers_sign_and_half_its_size(tmp_path, k_nav, k_optim, met, why):
    claim = claims(tmp_path, **{"reports/navigation.json": nav(k_nav, k_optim)})["nav_success"]
    assert claim.met is met and claim.why == why


@pytest.mark.parametrize("common_rr, met", [(0.70, False), (0.60, True)])
def test_loc_nerfs_rr_gap_is_taken_on_the_common_frames_and_needs_half_the_papers(tmp_path, common_rr, met):
    files = _with_common_frames()
    loc = copy.deepcopy(files["reports/localization.json"])
    loc["localization"]["loc_nerf"]["rr"] = loc["common_frames"]["methods"]["loc_nerf"]["rr"] = common_rr
    # on the full sequences (98.2 %) the gap would be over half the paper's -52.8 points either way; on the
    # common frames (93.3 %) -23.3 points is under half of it
    claim = claims(tmp_path, **{"reports/localization.json": loc})["loc_nerf_rr"]
    assert claim.met is met and claim.ours == f"{100 * common_rr:.1f} % vs 93.3 %"
    assert (claim.why == "-23.3 points is under half the paper's -52.8 points") is not met


def test_the_tolerance_is_written_under_the_claims_table(tmp_path):
    text = targets_markdown(list(claims(tmp_path).values()))
    table, note = text.rstrip().rsplit("\n\n", 1)
    assert table.startswith("| claim of the paper |") and note == RELATIVE_NOTE
    assert "only when our effect has the paper's sign and at least half its size" in note
