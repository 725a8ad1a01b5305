"""Table II on the frames every method ran on: each row's errors at exactly those frames, from its own run."""

import numpy as np
import pytest

from rnr.evaluation.common_frames import common_frames, common_frames_block, describe_frame_set, on_frames
from rnr.evaluation.localization import FrameRecord, summarise


def records(frames, errors, ms=10.0):
    return [FrameRecord(frame=f, estimate=np.zeros(3), truth=np.zeros(3), e_dist=e, e_ori=1.0, ms=ms,
                        predict_only=False, converged=False) for f, e in zip(frames, errors, strict=True)]


def scene(full_errors, baseline_errors, stride=5):
    """A filter on the whole sequence, a baseline on its first frames only."""
    frames = [stride * k for k in range(len(full_errors))]
    return {"filter": records(frames, full_errors), "baseline": records(frames[:len(baseline_errors)],
                                                                        baseline_errors, ms=900.0)}


def test_every_row_is_summarised_on_the_frames_all_ran_on_with_its_own_errors_there():
    # the filter fails its first frame of each scene (start-up) and nothing after: on all frames its RR is 5/6,
    # on the two frames the baseline ran on it is 2/4 (the 0.5 the same-frame comparison has to show)
    scenes = {"a": scene([2.0, 0.1, 0.1], [0.2, 0.3]), "b": scene([1.5, 0.2, 0.1], [0.9, 0.1])}
    block = common_frames_block(scenes, ("filter", "baseline"), 0.5, 5)
    assert block["frames"] == 4 and block["sequence_frames"] == 6
    assert block["frame_set"] == ("the first 2 frames of each of the 2 test scenes' evaluation sequences "
                                  "(frame stride 5)")
    f, b = block["methods"]["filter"], block["methods"]["baseline"]
    assert f["rr"] == 0.5 and f["e_dist"] == pytest.approx((2.0 + 0.1 + 1.5 + 0.2) / 4) and f["frames"] == 4
    assert f["frames_run"] == 6 and b["frames_run"] == 4
    assert b == summarise(scenes["a"]["baseline"] + scenes["b"]["baseline"], 0.5) | {"frames_run": 4}
    assert summarise(scenes["a"]["filter"] + scenes["b"]["filter"], 0.5)["rr"] == pytest.approx(4 / 6)


def test_the_common_frames_are_those_every_method_has_a_record_of_in_sequence_order():
    recs = {"a": records([0, 5, 10, 15], [0.1] * 4), "b": records([15, 5], [0.2, 0.2]),
            "c": records([5, 10, 15], [0.3] * 3)}
    assert common_frames(recs, ("a", "b", "c")) == [5, 15]
    assert [r.e_dist for r in on_frames(recs["b"], [5, 15])] == [0.2, 0.2]
    with pytest.raises(ValueError, match=r"no record of frames \[0\]"):
        on_frames(recs["b"], [0, 5])


def test_the_frame_set_is_named_by_what_it_holds():
    seq = {"s1": [0, 5, 10], "s2": [0, 5, 10, 15]}
    assert describe_frame_set(seq, seq, 5) == \
        "every frame of the 2 test scenes' evaluation sequences (frame stride 5)"
    assert describe_frame_set(seq, {"s1": [0, 5], "s2": [0, 5, 10]}, 5) == \
        "the first 2-3 frames of each of the 2 test scenes' evaluation sequences (frame stride 5)"
    assert describe_frame_set({"s1": [0, 5, 10]}, {"s1": [0]}, 1) == \
        "the first frame of the test scene's evaluation sequence (frame stride 1)"
    assert describe_frame_set(seq, {"s1": [5], "s2": [0, 15]}, 5) == \
        "the 3 frames of the 2 test scenes' evaluation sequences (frame stride 5) that every method ran on"


def test_with_every_method_on_every_frame_the_common_frames_are_the_sequences():
    scenes = {"a": scene([0.1, 0.9], [0.2, 0.3])}
    block = common_frames_block(scenes, ("filter", "baseline"), 0.5, 5)
    assert block["frames"] == block["sequence_frames"] == 2 and block["frame_set"].startswith("every frame")
    assert block["methods"]["filter"] == summarise(scenes["a"]["filter"], 0.5) | {"frames_run": 2}
