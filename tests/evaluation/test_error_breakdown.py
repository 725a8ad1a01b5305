import numpy as np
import pytest

from rnr.evaluation.error_breakdown import (
    breakdown_markdown,
    error_breakdown,
    failure_runs,
    load_tracks,
    method_breakdowns,
)


def test_failure_runs_finds_every_run_with_its_start_and_length():
    f = np.array([True, True, False, True, False, False, True])
    assert failure_runs(f) == [(0, 2), (3, 1), (6, 1)]
    assert failure_runs(np.zeros(4, dtype=bool)) == []


def test_breakdown_splits_the_mean_into_start_up_steady_state_and_failures():
    tracks = {"a": np.array([2.0, 0.6, 0.1, 0.1]), "b": np.array([0.2, 0.1, 0.9])}
    out = error_breakdown(tracks, success_m=0.5, warmup=2)
    e = np.concatenate(list(tracks.values()))
    assert out["frames"] == 7 and out["failures"] == 3
    assert out["e_dist"] == pytest.approx(e.mean()) and out["rr"] == pytest.approx(4 / 7)
    assert out["e_dist_localized"] == pytest.approx(0.5 / 4)
    assert out["failure_share_of_error"] == pytest.approx(3.5 / 4.0)
    assert out["start_up"] == {"frames": 4, "failures": 2, "e_dist": pytest.approx(2.9 / 4), "rr": 0.5}
    assert out["steady"] == {"frames": 3, "failures": 1, "e_dist": pytest.approx(1.1 / 3), "rr": pytest.approx(2 / 3)}
    assert out["failure_runs"] == 2 and out["failure_runs_in_start_up"] == 1 and out["longest_failure_run"] == 2
    assert out["scenes"]["a"]["settled_from"] == 2 and out["scenes"]["b"]["settled_from"] is None
    assert out["scenes"]["a"]["longest_failure_run"] == 2


def test_a_scene_that_never_fails_is_settled_from_its_first_frame():
    out = error_breakdown({"a": np.array([0.1, 0.2])}, success_m=0.5, warmup=5)
    assert out["scenes"]["a"]["settled_from"] == 0 and out["failure_share_of_error"] == 0.0
    assert out["steady"] == {"frames": 0, "failures": 0, "e_dist": None, "rr": None}


def test_bad_tracks_are_rejected():
    with pytest.raises(ValueError, match="non-finite"):
        error_breakdown({"a": np.array([0.1, np.nan])}, 0.5, 1)
    with pytest.raises(ValueError, match="no scenes"):
        error_breakdown({}, 0.5, 1)


def test_tracks_are_read_as_eval_localization_writes_them(tmp_path):
    path = tmp_path / "tracks.npz"
    np.savez_compressed(path, **{"s1/rnr_map_pf/e_dist": np.array([0.7, 0.1]), "s1/rnr_map_pf/frame": np.array([0, 5]),
                                 "s2/rnr_map_pf/e_dist": np.array([0.2]), "s2/rnr_map/e_dist": np.array([0.3])})
    tracks = load_tracks(path)
    assert sorted(tracks) == ["s1", "s2"] and list(tracks["s1"]["rnr_map_pf"]["frame"]) == [0, 5]
    out = method_breakdowns(tracks, ("rnr_map_pf", "rnr_map", "loc_nerf"), 0.5, 1)
    assert sorted(out) == ["rnr_map", "rnr_map_pf"] and out["rnr_map_pf"]["frames"] == 3
    np.savez(tmp_path / "bad.npz", **{"flat": np.zeros(2)})
    with pytest.raises(ValueError, match="bad.npz.*flat"):
        load_tracks(tmp_path / "bad.npz")


def test_the_markdown_table_has_a_row_per_method_under_its_paper_label():
    out = {"rnr_map_pp_pf": error_breakdown({"a": np.array([0.9, 0.1, 0.1])}, 0.5, 1)}
    table = breakdown_markdown(out, 1, 0.5).splitlines()
    assert table[0].count("|") == table[1].count("|") == table[2].count("|")
    assert table[2].startswith("| RNR-Map++ w/ PF | 3 | 0.367 | 66.7 % | 0.100 | 82 % | 1 / 0.900 | "
                               "0 / 0.100 / 100.0 % |")
