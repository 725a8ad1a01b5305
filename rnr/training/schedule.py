"""Learning-rate schedules for the training loops (a function of the step only, so resuming is exact)."""

from __future__ import annotations

import math


def warmup_cosine(step: int, total: int, warmup: int, final_ratio: float) -> float:
    """Multiplier of the base learning rate at ``step`` (0-based) of ``total``.

    Linear warm-up from ``1 / warmup`` to 1 over the first ``warmup`` steps, then a half cosine from 1 down
    to ``final_ratio`` at the last step.  ``final_ratio = 1`` with ``warmup = 0`` is a constant rate.
    """
    if total < 1:
        raise ValueError(f"total steps must be >= 1, got {total}")
    if not 0.0 <= final_ratio <= 1.0:
        raise ValueError(f"final_ratio must lie in [0, 1], got {final_ratio}")
    if warmup > 0 and step < warmup:
        return (step + 1) / warmup
    span = max(total - warmup - 1, 1)
    progress = min(max(step - warmup, 0) / span, 1.0)
    return final_ratio + (1.0 - final_ratio) * 0.5 * (1.0 + math.cos(math.pi * progress))
