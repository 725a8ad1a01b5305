"""Pixel weights beta of the weighted map (eq. 6): a softmax of the encoder's logits B_t per image."""

from __future__ import annotations

import torch
from torch import Tensor


def pixel_weights(logits: Tensor | None, valid: Tensor) -> Tensor:
    """beta [B, H, W] from ``logits`` [B, H, W] (or None) and ``valid`` [B, H, W] bool.

    With logits: beta = softmax(B_t) taken over the valid pixels of each image only, so beta sums
    to 1 over them and is 0 elsewhere (pass the pixels that will be registered, see
    ``registration_mask``).  An image with no valid pixel gets all zeros (no NaN, and no NaN in
    the gradient).  With ``logits`` None (the original RNR-Map): every valid pixel weighs 1, so the
    mask N counts pixels.
    """
    if logits is None:
        return valid.to(torch.get_default_dtype())
    if logits.shape != valid.shape:
        raise ValueError(f"logits {tuple(logits.shape)} and valid {tuple(valid.shape)} differ in shape")
    flat, keep = logits.flatten(1), valid.flatten(1)
    masked = flat.masked_fill(~keep, float("-inf"))
    masked = torch.where(keep.any(dim=1, keepdim=True), masked, torch.zeros_like(masked))  # empty image: no -inf row
    return (torch.softmax(masked, dim=1) * keep).view_as(logits)


@torch.no_grad()
def logit_spread(logits: Tensor, valid: Tensor, bound: float) -> dict[str, float]:
    """How much the weight head discriminates: ``logits`` [B, H, W] (bounded), ``valid`` [B, H, W] bool.

    ``logit_std``: the spread of the logits over each image's valid pixels, averaged over the images
    (0 = beta uniform); ``logit_saturated``: the share of valid pixels within 1 % of +-``bound``,
    where tanh passes almost no gradient (1 with ``logit_std`` 0 = a dead head stuck at the bound).
    Images without a valid pixel are left out; with none at all both are NaN.
    """
    stds, saturated, total = [], 0, 0
    for lg, keep in zip(logits, valid, strict=True):
        values = lg[keep]
        if values.numel() == 0:
            continue
        stds.append(float(values.std(unbiased=False)))
        saturated += int((values.abs() >= 0.99 * bound).sum())
        total += values.numel()
    if not total:
        return {"logit_std": float("nan"), "logit_saturated": float("nan")}
    return {"logit_std": sum(stds) / len(stds), "logit_saturated": saturated / total}


def mean_spread(spreads: list[dict[str, float]]) -> dict[str, float]:
    """The mean of several :func:`logit_spread` results, key by key ({} for none)."""
    return {k: sum(sp[k] for sp in spreads) / len(spreads) for k in spreads[0]} if spreads else {}
