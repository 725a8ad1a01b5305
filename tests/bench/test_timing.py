"""The timing harness: call counts, warm-up untimed, budget, schema (with a fake clock: no timed assertions)."""

import json
import math

import numpy as np
import pytest
import torch

from rnr.bench.timing import Timing, measure, peak_memory, summarise


class FakeClock:
    """A clock that advances only inside ``fn``: each call of ``fn`` lasts the next of ``durations`` (s)."""

    def __init__(self, durations):
        self.now = 0.0
        self.durations = list(durations)
        self.calls = 0

    def __call__(self):
        return self.now

    def fn(self):
        self.now += self.durations[self.calls]
        self.calls += 1


def test_warmup_is_not_timed_and_counts_add_up():
    clock = FakeClock([100.0, 100.0] + [0.001 * k for k in range(1, 6)])  # 2 slow warm-ups, 5 timed calls
    t = measure(clock.fn, warmup=2, repeats=5, memory=False, clock=clock)
    assert clock.calls == 7
    assert t.n == 5
    assert t.median_ms == pytest.approx(3.0)
    assert t.p10_ms == pytest.approx(np.percentile([1, 2, 3, 4, 5], 10))
    assert t.p90_ms == pytest.approx(np.percentile([1, 2, 3, 4, 5], 90))
    assert t.threads == torch.get_num_threads()
    assert math.isnan(t.peak_mb)


def test_memory_is_taken_on_one_extra_untimed_call():
    clock = FakeClock([0.001] * 4 + [100.0])  # the memory call is slow: it must not show in the timings
    t = measure(clock.fn, warmup=1, repeats=3, memory=True, clock=clock)
    assert clock.calls == 5 and t.n == 3
    assert t.median_ms == pytest.approx(1.0)
    assert t.peak_mb >= 0 and t.peak_method.startswith("cpu")


def test_budget_cuts_repeats_and_warmups_but_keeps_the_minimums():
    clock = FakeClock([2.0] * 20)  # every call 2 s, budget 1 s
    t = measure(clock.fn, warmup=3, repeats=10, memory=False, max_seconds=1.0, min_repeats=3, clock=clock)
    assert t.n == 3
    assert clock.calls == 1 + 3  # one warm-up, then the minimum of timed calls
    clock = FakeClock([2.0] * 20)
    t = measure(clock.fn, warmup=0, repeats=10, memory=False, max_seconds=1.0, min_repeats=1, clock=clock)
    assert t.n == 1 and clock.calls == 1
    clock = FakeClock([0.001] * 30)  # fast calls: the budget never binds
    t = measure(clock.fn, warmup=2, repeats=20, memory=False, max_seconds=1.0, clock=clock)
    assert t.n == 20 and clock.calls == 22


def test_setup_runs_untimed_before_every_call_and_sync_after():
    clock = FakeClock([0.001] * 10)
    order = []

    def setup():
        clock.now += 50.0  # setup time must not show in the timings
        order.append("setup")

    def fn():
        clock.fn()
        order.append("fn")

    t = measure(fn, warmup=1, repeats=3, memory=False, setup=setup, sync=lambda: order.append("sync"), clock=clock)
    assert order == ["setup", "fn", "sync"] * 4
    assert t.median_ms == pytest.approx(1.0)


def test_bad_arguments_are_value_errors():
    with pytest.raises(ValueError, match="repeats"):
        measure(lambda: None, warmup=0, repeats=0)
    with pytest.raises(ValueError, match="warmup"):
        measure(lambda: None, warmup=-1, repeats=1)
    with pytest.raises(ValueError, match="max_seconds"):
        measure(lambda: None, warmup=0, repeats=1, max_seconds=0)
    with pytest.raises(ValueError, match="no times"):
        summarise([])


def test_timing_schema_is_json_ready():
    t = Timing(1.23456789, 1.0, 2.0, 5, 2, float("nan"), "")
    d = t.to_dict()
    assert set(d) == {"median_ms", "p10_ms", "p90_ms", "n", "threads", "peak_mb", "peak_method"}
    assert d["median_ms"] == 1.2346 and d["peak_mb"] is None
    json.dumps(d, allow_nan=False)


def test_peak_memory_sees_a_numpy_allocation():
    peak, method = peak_memory(lambda: np.ones(4_000_000))  # 32 MB, freed at once
    assert "tracemalloc" in method
    assert peak >= 25.0
