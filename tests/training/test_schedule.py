"""The learning-rate schedule: warm-up, cosine decay, bounds."""

import math

import pytest

from rnr.training.schedule import warmup_cosine


def test_warmup_rises_linearly_then_the_cosine_falls_to_the_final_ratio():
    f = [warmup_cosine(s, 100, 10, 0.1) for s in range(100)]
    assert f[:10] == pytest.approx([(s + 1) / 10 for s in range(10)])
    assert f[10] == pytest.approx(1.0) and f[-1] == pytest.approx(0.1)
    assert all(a >= b for a, b in zip(f[10:], f[11:], strict=False))  # monotone decay after the warm-up
    mid = 10 + (100 - 10 - 1) / 2
    assert warmup_cosine(math.floor(mid), 100, 10, 0.1) == pytest.approx(0.55, abs=0.02)


def test_no_warmup_and_ratio_one_is_constant_and_bad_arguments_are_refused():
    assert {warmup_cosine(s, 7, 0, 1.0) for s in range(7)} == {1.0}
    assert warmup_cosine(0, 1, 0, 0.0) == 1.0  # a one-step run trains at the base rate
    with pytest.raises(ValueError, match="total"):
        warmup_cosine(0, 0, 0, 0.5)
    with pytest.raises(ValueError, match="final_ratio"):
        warmup_cosine(0, 10, 0, 1.5)
