"""Heatmap: argmax convention, trilinear lookup against the loop reference, sampling."""

import math

import numpy as np
import pytest
import torch

from rnr.localization.heatmap import Heatmap, lookup_reference


def _random_heatmap(R=6, U=5, V=7, seed=0, masked=True):
    g = torch.Generator().manual_seed(seed)
    logits = torch.randn(R, U, V, generator=g)
    if masked:
        logits[:, 1, 2] = -math.inf
        logits[:, 4, :] = -math.inf
    return Heatmap(torch.log_softmax(logits.reshape(-1), 0).reshape(R, U, V).float(), (-1.0, 2.0), 0.25)


def test_argmax_is_cell_centre_and_bin_angle():
    lp = torch.full((4, 3, 5), -math.inf)
    lp[3, 2, 1] = 0.0
    hm = Heatmap(lp, (1.0, -2.0), 0.5)
    assert (hm.R, hm.U, hm.V) == (4, 3, 5)
    np.testing.assert_allclose(hm.argmax(), [1.0 + 2.5 * 0.5, -2.0 + 1.5 * 0.5, -math.pi / 2], atol=1e-12)
    np.testing.assert_allclose(hm.angles.numpy(), [0, math.pi / 2, math.pi, 3 * math.pi / 2])


def test_lookup_equals_reference_and_is_finite():
    hm = _random_heatmap()
    g = torch.Generator().manual_seed(1)
    n = 300
    xya = torch.stack([torch.rand(n, generator=g, dtype=torch.float64) * 2.5 - 1.6,  # reaches off the map
                       torch.rand(n, generator=g, dtype=torch.float64) * 2.5 + 1.7,
                       (torch.rand(n, generator=g, dtype=torch.float64) - 0.5) * 6 * math.pi], 1)
    xya[0] = torch.tensor([math.nan, 0.0, 0.0], dtype=torch.float64)
    fast = hm.lookup(xya, log_floor=-20.0)
    ref = lookup_reference(hm, xya, log_floor=-20.0)
    assert torch.isfinite(fast).all()
    torch.testing.assert_close(fast, ref, rtol=0, atol=1e-9)
    assert fast[0] == -20.0
    # float32 poses give float32 values, equal to the float64 ones up to float32 rounding of the poses
    fast32 = hm.lookup(xya.float(), log_floor=-20.0)
    assert fast32.dtype == torch.float32 and torch.isfinite(fast32).all()
    torch.testing.assert_close(fast32.double(), lookup_reference(hm, xya.float().double(), -20.0), rtol=0, atol=1e-4)
    # NaN entries of the heatmap count as the floor, like -inf
    nan = Heatmap(hm.log_prob.masked_fill(~torch.isfinite(hm.log_prob), math.nan), hm.origin_xy, hm.cell_size)
    torch.testing.assert_close(nan.lookup(xya, -20.0), fast, rtol=0, atol=0)


def test_lookup_hits_cell_values_at_centres_and_wraps_yaw():
    hm = _random_heatmap(masked=False)
    x0, y0 = hm.origin_xy
    s = hm.cell_size
    u, v, r = 2, 3, 5
    centre = torch.tensor([[x0 + (u + 0.5) * s, y0 + (v + 0.5) * s, 2 * math.pi * r / hm.R]], dtype=torch.float64)
    assert float(hm.lookup(centre, -20.0)) == pytest.approx(float(hm.log_prob[r, u, v]), abs=1e-6)
    # half way between the last bin and bin 0 averages the two (the yaw axis is circular)
    mid = centre.clone()
    mid[0, 2] = -math.pi / hm.R
    expect = 0.5 * (float(hm.log_prob[hm.R - 1, u, v]) + float(hm.log_prob[0, u, v]))
    assert float(hm.lookup(mid, -20.0)) == pytest.approx(expect, abs=1e-6)
    far = torch.tensor([[100.0, 100.0, 0.0]], dtype=torch.float64)
    assert float(hm.lookup(far, -20.0)) == -20.0


def test_sample_follows_probabilities_and_stays_in_cells():
    lp = torch.full((4, 3, 3), -math.inf)
    lp[1, 0, 2] = math.log(0.75)
    lp[3, 2, 0] = math.log(0.25)
    hm = Heatmap(lp, (0.0, 0.0), 1.0)
    xya = hm.sample(4000, torch.Generator().manual_seed(0))
    assert xya.shape == (4000, 3)
    first = (xya[:, 0] < 1) & (xya[:, 1] >= 2)
    second = (xya[:, 0] >= 2) & (xya[:, 1] < 1)
    assert bool((first | second).all())
    assert abs(first.double().mean().item() - 0.75) < 0.03
    assert bool((torch.abs(xya[first, 2] - math.pi / 2) <= math.pi / 4 + 1e-9).all())
    assert bool((torch.abs(torch.abs(xya[second, 2]) - math.pi / 2) <= math.pi / 4 + 1e-9).all())
    again = hm.sample(4000, torch.Generator().manual_seed(0))
    assert torch.equal(xya, again)


_DEVICES = ["cpu"] + (["cuda"] if torch.cuda.is_available() else [])


@pytest.mark.parametrize("device", _DEVICES)
def test_sample_with_the_filters_cpu_generator_on_any_device(device):
    hm = _random_heatmap()
    on_device = Heatmap(hm.log_prob.to(device).requires_grad_(), hm.origin_xy, hm.cell_size)
    xya = on_device.sample(500, torch.Generator().manual_seed(3))  # a CPU generator, as the filter's
    assert xya.device.type == "cpu" and xya.dtype == torch.float64
    assert torch.equal(xya, hm.sample(500, torch.Generator().manual_seed(3)))


def test_bad_heatmaps_raise():
    with pytest.raises(ValueError, match="R, U, V"):
        Heatmap(torch.zeros(3, 3), (0.0, 0.0), 0.25)
    with pytest.raises(ValueError, match="finite"):
        Heatmap(torch.full((2, 2, 2), -math.inf), (0.0, 0.0), 0.25).sample(3, torch.Generator())
