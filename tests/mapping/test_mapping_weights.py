import math

import pytest
import torch

from rnr.mapping.weights import logit_spread, pixel_weights


def test_beta_is_a_softmax_over_the_valid_pixels_of_each_image():
    gen = torch.Generator().manual_seed(0)
    logits = torch.randn(3, 4, 5, generator=gen)
    valid = torch.rand(3, 4, 5, generator=gen) > 0.4
    valid[2] = False  # an image with no valid pixel
    beta = pixel_weights(logits, valid)
    torch.testing.assert_close(beta[:2].sum(dim=(1, 2)), torch.ones(2))
    assert (beta[~valid] == 0).all() and (beta[2] == 0).all() and torch.isfinite(beta).all()
    for i in range(2):
        torch.testing.assert_close(beta[i][valid[i]], torch.softmax(logits[i][valid[i]], dim=0))


def test_gradient_is_finite_with_an_empty_image():
    logits = torch.randn(2, 3, 3, requires_grad=True)
    valid = torch.ones(2, 3, 3, dtype=torch.bool)
    valid[1] = False
    (pixel_weights(logits, valid) * torch.arange(9.0).view(1, 3, 3)).sum().backward()
    assert torch.isfinite(logits.grad).all() and logits.grad[0].abs().sum() > 0 and (logits.grad[1] == 0).all()


def test_without_logits_every_valid_pixel_weighs_one():
    valid = torch.rand(2, 4, 5) > 0.5
    beta = pixel_weights(None, valid)
    assert beta.dtype == torch.float32
    assert torch.equal(beta, valid.float())


def test_logit_spread_tells_a_live_head_from_one_stuck_at_the_bound():
    valid = torch.ones(2, 3, 4, dtype=torch.bool)
    valid[1, 0] = False  # excluded pixels do not count
    stuck = torch.full((2, 3, 4), 5.0)
    stuck[1, 0] = -5.0
    assert logit_spread(stuck, valid, 5.0) == {"logit_std": 0.0, "logit_saturated": 1.0}
    live = torch.tensor([-1.0, 1.0]).repeat(12).view(2, 3, 4)
    live[0, 0, 0] = 4.96  # within 1 % of the bound
    spread = logit_spread(live, valid, 5.0)
    assert spread["logit_saturated"] == pytest.approx(1 / 20)
    expected = (live[0].std(unbiased=False) + live[1][valid[1]].std(unbiased=False)) / 2
    assert spread["logit_std"] == pytest.approx(float(expected))
    empty = logit_spread(live, torch.zeros_like(valid), 5.0)
    assert math.isnan(empty["logit_std"]) and math.isnan(empty["logit_saturated"])
