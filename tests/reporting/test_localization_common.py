"""Table II's column group on the frames every method ran on: the checked block, the Markdown and the LaTeX."""

import copy

import pytest

from rnr.errors import DataError
from rnr.reporting.localization_common import common_frames_metrics
from rnr.reporting.localization_table import (
    METHODS,
    localization_latex,
    localization_markdown,
    localization_metrics,
)


def row(e_dist, e_ori, rr, ms):
    return {"e_dist": e_dist, "e_ori": e_ori, "rr": rr, "ms": ms}


LOC = {"localization": {"rnr_map": row(0.412, 15.2, 0.861, 21.4), "rnr_map_pf": row(0.171, 6.1, 0.944, 27.9),
                        "rnr_map_pp": row(0.338, 11.7, 0.902, 22.6), "rnr_map_pp_pf": row(0.131, 4.52, 0.967, 28.7),
                        "loc_nerf": row(1.671, 41.3, 0.217, 1198.7),
                        "map_centre": row(2.1, None, 0.05, None) | {"note": "no image"}}}
FULL, SHARED = 240, 120


def common_row(e_dist, e_ori, rr, ms, frames_run=FULL):
    return row(e_dist, e_ori, rr, ms) | {"frames": SHARED, "frames_run": frames_run, "e_dist_median": 0.1}


def common_json():
    return {"frame_set": "the first 20 frames of each of the 6 test scenes' evaluation sequences (frame stride 5)",
            "frames": SHARED, "sequence_frames": FULL,
            "methods": {"rnr_map": common_row(0.786, 23.9, 0.658, 65.3),
                        "rnr_map_pf": common_row(0.165, 3.7, 0.95, 59.8),
                        "rnr_map_pp": common_row(1.022, 31.0, 0.55, 70.5),
                        "rnr_map_pp_pf": common_row(0.172, 3.14, 0.933, 73.0),
                        "loc_nerf": common_row(1.671, 41.3, 0.217, 1198.7, SHARED),
                        "rnr_map_optim": common_row(0.411, 7.58, 0.783, 190.2, SHARED),
                        "rnr_map_pp_pf_cluster": common_row(0.17, 3.1, 0.967, 74.2),
                        "map_centre": common_row(2.3, None, 0.04, None)}}


def checked(common=None):
    data = copy.deepcopy(LOC) | {"common_frames": common or common_json()}
    loc, notes = localization_metrics(data, "loc.json")
    return loc, notes, common_frames_metrics(data, "loc.json", [m for m in (*METHODS, "map_centre")])


def test_the_table_sets_every_row_on_the_common_frames_beside_its_full_sequence_numbers():
    loc, notes, common = checked()
    md = localization_markdown(loc, notes, common)
    assert ("| Method | full sequences (240 frames): e_dist (m) ↓ | e_ori (°) ↓ | RR (%) ↑ | time (ms) ↓ | rate (Hz) ↑ "
            "| on the 120 frames every method ran on: e_dist (m) ↓ | e_ori (°) ↓ | RR (%) ↑ |") in md
    # the filter on its whole sequences (96.7 %) and on the frames Loc-NeRF ran on (93.3 %), in one row
    assert "| RNR-Map++ w/ PF | 0.131 (0.119) | 4.520 (4.117) | 96.7 (97.1) | 28.7 (33.8) | 34.84 (29.59) | 0.172 | " \
           "3.140 | 93.3 |" in md
    # Loc-NeRF ran on the common frames only: no full-sequence numbers of its own, its time kept
    assert "| Loc-NeRF | – (1.472) | – (44.738) | – (44.3) | 1198.7 (2340.0) | 0.83 (0.43) | 1.671 | 41.300 | " \
           "21.7 |" in md
    assert "| RNR-Map w/ Optim. (Table III's baseline) | – (–) | – (–) | – (–) | 190.2 (–) |" in md
    assert md.index("| Loc-NeRF |") < md.index("| RNR-Map w/ Optim.") < md.index("| RNR-Map |")
    assert "| Map centre (no image; trivial baseline) ¹ | 2.100 (–) | n/a (–) | 5.0 (–) | n/a (–) | n/a (–) | 2.300 " \
           "| n/a | 4.0 |" in md
    assert ("On the 120 frames every method ran on: the first 20 frames of each of the 6 test scenes' evaluation "
            "sequences (frame stride 5), every row's errors at those frames") in md
    assert "Compare rows within a column group only." in md
    assert ("Each full-sequence cell: ours (the paper's, ScanNet test scenes; – where the paper gives none); each "
            "cell on the common frames: ours.") in md


def test_the_latex_table_has_the_column_group_and_bolds_each_columns_best():
    loc, _, common = checked()
    tex = localization_latex(loc, common)
    assert r"\begin{tabular}{l|cccc|ccc}" in tex
    assert r" & \multicolumn{4}{c|}{Full sequences (240 frames)} & \multicolumn{3}{c}{The 120 frames every method " \
           r"ran on} \\" in tex
    assert r"Loc-NeRF & -- & -- & -- & 1198.7 & 1.671 & 41.300 & 21.7 \\" in tex
    # each column's best among the rows that share its frames: on the whole sequences RNR-Map++ w/ PF, on the
    # common frames RNR-Map w/ PF (e_dist, RR)
    assert r"RNR-Map++ w/ PF & \textbf{0.131} & \textbf{4.520} & \textbf{96.7} & 28.7 & 0.172 & \textbf{3.140} & " \
           r"93.3 \\" in tex
    assert r"RNR-Map w/ PF & 0.171 & 6.100 & 94.4 & 27.9 & \textbf{0.165} & 3.700 & \textbf{95.0} \\" in tex


def test_without_the_block_or_with_every_method_on_every_frame_the_table_has_one_group():
    loc, notes, _ = checked()
    assert "every method ran on" not in localization_markdown(loc, notes)
    assert "multicolumn" not in localization_latex(loc)
    every = common_json()
    every["frames"] = FULL
    for r in every["methods"].values():
        r.update(frames=FULL, frames_run=FULL)
    loc, notes, common = checked(every)
    md = localization_markdown(loc, notes, common)
    assert "| Method | e_dist (m) ↓ |" in md and "Every method ran on every frame: the first 20" in md
    assert "| Loc-NeRF | 1.671 (1.472) |" in md and "multicolumn" not in localization_latex(loc, common)


@pytest.mark.parametrize("edit, message", [
    (lambda c: c.pop("frame_set"), "common_frames.frame_set"),
    (lambda c: c["methods"].pop("loc_nerf"), "common_frames.methods.loc_nerf"),
    (lambda c: c["methods"]["rnr_map"].update(frames=119), "is not the block's 120 common frames"),
    (lambda c: c["methods"]["rnr_map"].update(frames_run=241), "common_frames.methods.rnr_map.frames_run"),
    (lambda c: c["methods"]["rnr_map"].update(rr=1.2), "common_frames.methods.rnr_map.rr"),
    (lambda c: c.update(frames=300), "common_frames.frames"),
])
def test_a_bad_block_names_its_key(edit, message):
    common = common_json()
    edit(common)
    with pytest.raises(DataError, match=message):
        checked(common)
