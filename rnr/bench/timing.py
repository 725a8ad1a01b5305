"""A small timing harness: untimed warm-up calls, timed repeats, percentiles, peak memory.

``measure`` never changes the thread count: the caller sets ``torch.set_num_threads`` and the
count in force is recorded in the result.  On CUDA every timed call ends with
``torch.cuda.synchronize`` (or the ``sync`` given), so asynchronous kernels are inside the timing.

Peak memory is taken on one more, untimed call after the timed ones:

* CUDA: ``torch.cuda.max_memory_allocated`` above what was allocated before the call;
* CPU: the larger of the ``tracemalloc`` peak (NumPy and Python allocations) and the growth of the
  resident set above its level before the call, sampled every millisecond from ``/proc/self/statm``
  (torch's CPU tensors are not traced by ``tracemalloc``).  Freed heap is handed back with
  ``malloc_trim`` first where glibc has it; still a lower bound when the allocator reuses memory
  the process already holds.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import dataclasses
import os
import resource
import threading
import time
import tracemalloc
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import torch

MB = 1024.0 * 1024.0


@dataclass(frozen=True)
class Timing:
    """Wall times of ``n`` timed calls, milliseconds; ``peak_mb`` of one extra call (NaN if not measured)."""

    median_ms: float
    p10_ms: float
    p90_ms: float
    n: int
    threads: int
    peak_mb: float = float("nan")
    peak_method: str = ""

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: milliseconds and megabytes rounded to 4 decimals."""
        out = asdict(self)
        for key in ("median_ms", "p10_ms", "p90_ms", "peak_mb"):
            out[key] = None if not np.isfinite(out[key]) else round(float(out[key]), 4)
        return out


def cuda_sync() -> Callable[[], None] | None:
    """``torch.cuda.synchronize`` when CUDA has been initialised in this process, else None."""
    if torch.cuda.is_available() and torch.cuda.is_initialized():
        return torch.cuda.synchronize
    return None


def summarise(times_ms: list[float] | np.ndarray, threads: int | None = None) -> Timing:
    """Median and 10th / 90th percentiles (linear interpolation) of ``times_ms`` [n]; ValueError if empty."""
    t = np.asarray(times_ms, dtype=np.float64)
    if t.size == 0:
        raise ValueError("summarise: no times to summarise")
    p10, med, p90 = np.percentile(t, [10, 50, 90])
    return Timing(float(med), float(p10), float(p90), int(t.size),
                  torch.get_num_threads() if threads is None else threads)


def measure(fn: Callable[[], Any], warmup: int, repeats: int, sync: Callable[[], None] | None = None,
            memory: bool = True, max_seconds: float | None = None, min_repeats: int = 3,
            setup: Callable[[], Any] | None = None, clock: Callable[[], float] = time.perf_counter) -> Timing:
    """Call ``fn()`` ``warmup`` times untimed, then ``repeats`` times each timed with ``clock`` (seconds).

    ``memory``: the peak memory is taken on one more, untimed call after the timed ones (not on the
    first call, whose lazy imports and initialisation would count; ``tracemalloc`` slows imports).
    ``sync`` runs after each call, inside its timing; by default ``torch.cuda.synchronize`` when CUDA is
    in use.  ``max_seconds``: once the warm-up calls have taken that long the rest of the warm-up is
    skipped (at least one runs), and once the timed calls have, the rest of the repeats (at least
    ``min(min_repeats, repeats)`` run); ``Timing.n`` says how many were timed.  ``setup()``, if given,
    runs untimed before every call (e.g. to reset a filter's state, so that every call does the same
    work).  ValueError if ``warmup < 0``, ``repeats < 1``, ``min_repeats < 1`` or ``max_seconds <= 0``.
    """
    if warmup < 0 or repeats < 1 or min_repeats < 1:
        raise ValueError(f"measure: need warmup >= 0, repeats >= 1 and min_repeats >= 1, got warmup={warmup}, "
                         f"repeats={repeats}, min_repeats={min_repeats}")
    if max_seconds is not None and not max_seconds > 0:
        raise ValueError(f"measure: max_seconds must be > 0, got {max_seconds}")
    budget = float("inf") if max_seconds is None else float(max_seconds)
    sync = sync if sync is not None else cuda_sync()
    done = sync or (lambda: None)
    prepare = setup or (lambda: None)
    peak: tuple[float, str] = (float("nan"), "")
    start = clock()
    for i in range(warmup):
        if i >= 1 and clock() - start > budget:
            break
        prepare()
        fn()
        done()
    times: list[float] = []
    for i in range(repeats):
        if i >= min(min_repeats, repeats) and sum(times) / 1000.0 > budget:
            break
        prepare()
        t0 = clock()
        fn()
        done()
        times.append((clock() - t0) * 1000.0)
    if memory:
        prepare()
        peak = peak_memory(fn, done)
    return dataclasses.replace(summarise(times), peak_mb=peak[0], peak_method=peak[1])


def peak_memory(fn: Callable[[], Any], sync: Callable[[], None] | None = None) -> tuple[float, str]:
    """Peak memory of one call of ``fn`` in MB above the level before it, and how it was measured."""
    done = sync or (lambda: None)
    if torch.cuda.is_available() and torch.cuda.is_initialized():
        torch.cuda.synchronize()
        before = torch.cuda.memory_allocated()
        torch.cuda.reset_peak_memory_stats()
        fn()
        done()
        torch.cuda.synchronize()
        return (torch.cuda.max_memory_allocated() - before) / MB, "cuda max_memory_allocated"
    _malloc_trim()
    sampler = _RssSampler()
    tracing = tracemalloc.is_tracing()
    if not tracing:
        tracemalloc.start()
    tracemalloc.reset_peak()
    traced_before = tracemalloc.get_traced_memory()[0]
    with sampler:
        fn()
        done()
    traced_peak = tracemalloc.get_traced_memory()[1] - traced_before
    if not tracing:
        tracemalloc.stop()
    if sampler.available:
        return max(traced_peak / MB, sampler.growth_mb), "cpu max(tracemalloc peak, sampled RSS growth)"
    return traced_peak / MB, "cpu tracemalloc peak (no /proc/self/statm)"


def process_max_rss_mb() -> float:
    """The process's resident-set high-water mark so far (``getrusage`` ru_maxrss), MB."""
    kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return kb / 1024.0 if os.uname().sysname != "Darwin" else kb / MB


def _malloc_trim() -> None:
    name = ctypes.util.find_library("c")
    try:
        ctypes.CDLL(name).malloc_trim(0)
    except (OSError, AttributeError, TypeError):
        pass


class _RssSampler:
    """Samples the resident set every millisecond in a thread while the ``with`` block runs."""

    PATH = "/proc/self/statm"

    def __init__(self, interval_s: float = 0.001):
        self.interval_s = interval_s
        self.available = os.path.exists(self.PATH)
        self.page = os.sysconf("SC_PAGE_SIZE") if self.available else 0
        self.base = self.peak = 0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def _rss(self) -> int:
        with open(self.PATH) as f:
            return int(f.read().split()[1]) * self.page

    def _run(self) -> None:
        while not self._stop.is_set():
            self.peak = max(self.peak, self._rss())
            self._stop.wait(self.interval_s)

    def __enter__(self) -> _RssSampler:
        if self.available:
            self.base = self.peak = self._rss()
            self._thread = threading.Thread(target=self._run, daemon=True)
            self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        if self._thread is not None:
            self.peak = max(self.peak, self._rss())
            self._stop.set()
            self._thread.join()

    @property
    def growth_mb(self) -> float:
        return max(0, self.peak - self.base) / MB
