import numpy as np
import pytest

from rnr.evaluation.error_breakdown import BREAKDOWN_KEYS, error_breakdown, failure_runs, load_tracks, method_breakdowns


def test_failure_runs_finds_every_run_with_its_start_and_length():
    f = np.array([True, True, False, True, False, False, True])
    assert failure_runs(f) == [(0, 2), (3, 1), (6, 1)]
    assert failure_runs(np.zeros(4, dtype=bool)) == []


def test_breakdown_splits_the_error_into_start_up_lost_tracks_and_localized_frames():
    # a: fails on its first two frames (start-up), then localized; b: localized, lost on its last frame while the
    # filter called itself converged
    seqs = {"a": {"e_dist": np.array([2.0, 0.6, 0.1, 0.1]), "converged": np.array([False, True, True, True])},
            "b": {"e_dist": np.array([0.2, 0.1, 0.9]), "converged": np.array([False, True, True])}}
    out = error_breakdown(seqs, success_m=0.5)
    assert set(BREAKDOWN_KEYS) <= set(out)
    e = np.array([2.0, 0.6, 0.1, 0.1, 0.2, 0.1, 0.9])
    assert out["frames"] == 7 and out["failures"] == 3 and out["e_dist"] == pytest.approx(e.mean())
    assert out["rr"] == pytest.approx(4 / 7) and out["e_dist_localized"] == pytest.approx(0.5 / 4)
    assert out["failure_share_of_error"] == pytest.approx(3.5 / 4.0)
    assert out["start_up_failures"] == 2 and out["start_up_share_of_error"] == pytest.approx(2.6 / 4.0)
    assert out["e_dist_after_start_up"] == pytest.approx(1.4 / 5) and out["rr_after_start_up"] == pytest.approx(0.8)
    assert out["lost_failures"] == 1 and out["lost_runs"] == 1 and out["longest_run"] == 2
    assert out["confident_failures"] == 2  # a's frame 1 (0.6 m, converged) and b's last
    assert out["scenes"]["a"] == {"frames": 4, "failures": 2, "start_up_frames": 2, "longest_run": 2,
                                  "e_dist": pytest.approx(0.7)}
    assert out["scenes"]["b"]["start_up_frames"] == 0


def test_without_convergence_flags_confident_failures_are_unknown_and_clean_tracks_have_no_parts():
    out = error_breakdown({"a": {"e_dist": np.array([0.1, 0.2])}}, success_m=0.5)
    assert out["confident_failures"] is None and out["failures"] == out["start_up_failures"] == 0
    assert out["failure_share_of_error"] == 0.0 and out["rr_after_start_up"] == 1.0
    all_failed = error_breakdown({"a": {"e_dist": np.array([0.9, 0.8])}}, success_m=0.5)
    assert all_failed["start_up_failures"] == 2 and all_failed["e_dist_after_start_up"] is None
    assert all_failed["e_dist_localized"] is None


def test_bad_tracks_are_rejected_naming_the_scene():
    with pytest.raises(ValueError, match="'s2'.*non-finite"):
        error_breakdown({"s1": {"e_dist": np.array([0.1])}, "s2": {"e_dist": np.array([0.1, np.nan])}}, 0.5)
    with pytest.raises(ValueError, match="'s1': 1 converged flags, 2 frames"):
        error_breakdown({"s1": {"e_dist": np.array([0.1, 0.2]), "converged": np.array([True])}}, 0.5)
    with pytest.raises(ValueError, match="no sequences"):
        error_breakdown({}, 0.5)


def test_tracks_are_read_as_eval_localization_writes_them(tmp_path):
    path = tmp_path / "tracks.npz"
    np.savez_compressed(path, **{"s1/rnr_map_pf/e_dist": np.array([0.7, 0.1]), "s1/rnr_map_pf/frame": np.array([0, 5]),
                                 "s2/rnr_map_pf/e_dist": np.array([0.2]), "s2/rnr_map/e_dist": np.array([0.3])})
    tracks = load_tracks(path)
    assert sorted(tracks) == ["s1", "s2"] and list(tracks["s1"]["rnr_map_pf"]["frame"]) == [0, 5]
    out = method_breakdowns(tracks, ("rnr_map_pf", "rnr_map", "loc_nerf"), 0.5)
    assert sorted(out) == ["rnr_map", "rnr_map_pf"] and out["rnr_map_pf"]["frames"] == 3
    assert out["rnr_map_pf"]["start_up_failures"] == 1 and out["rnr_map"]["frames"] == 1
    np.savez(tmp_path / "bad.npz", **{"flat": np.zeros(2)})
    with pytest.raises(ValueError, match="bad.npz.*flat"):
        load_tracks(tmp_path / "bad.npz")
