"""height_r2: the share of the latents' variance that the pixels' heights alone explain."""

import numpy as np
import pytest
import torch

from rnr.mapping.height_share import height_features, height_r2


def _reference_r2(latents: torch.Tensor, heights: torch.Tensor, mask: torch.Tensor, bands: int) -> float:
    """R^2 of an ordinary least-squares fit (numpy lstsq, with an intercept) of the latents on gamma(z)."""
    y = latents.permute(0, 2, 3, 1)[mask].double().numpy()
    x = height_features(heights[mask].double(), bands).numpy()
    x = np.concatenate([x, np.ones((len(x), 1))], axis=1)
    coef, *_ = np.linalg.lstsq(x, y, rcond=None)
    return 1.0 - float(((y - x @ coef) ** 2).sum() / ((y - y.mean(0)) ** 2).sum())


def _frames(seed: int, height_share: float, b: int = 2, d: int = 8, h: int = 20, w: int = 24):
    """Latents [B, D, H, W] = height_share x a linear map of gamma(z) + the rest noise, heights in [0, 2.8] m."""
    gen = torch.Generator().manual_seed(seed)
    heights = torch.rand(b, h, w, generator=gen) * 2.8
    feats = height_features(heights.reshape(-1), 4)  # [BHW, 8]
    signal = feats @ torch.randn(8, d, generator=gen)
    noise = torch.randn(b * h * w, d, generator=gen) * signal.std()
    lat = height_share * signal + (1 - height_share) * noise
    mask = torch.rand(b, h, w, generator=gen) > 0.3
    return lat.reshape(b, h, w, d).permute(0, 3, 1, 2).contiguous(), heights, mask


@pytest.mark.parametrize("share", [0.0, 0.5, 0.9])
def test_height_r2_equals_a_least_squares_fit(share):
    lat, z, mask = _frames(0, share)
    assert float(height_r2(lat, z, mask, 4)) == pytest.approx(_reference_r2(lat, z, mask, 4), abs=1e-5)


def test_height_r2_is_near_one_for_a_function_of_height_and_near_zero_without_one():
    lat, z, mask = _frames(1, 1.0)
    assert float(height_r2(lat, z, mask, 4)) > 0.999
    lat, z, mask = _frames(2, 0.0, b=4, h=40, w=40)
    assert float(height_r2(lat, z, mask, 4)) < 0.01  # 8 features over ~4500 pixels of noise


def test_unregistered_pixels_do_not_count_and_gradients_reach_the_latents():
    lat, z, mask = _frames(3, 0.5)
    lat.requires_grad_(True)
    r2 = height_r2(lat, z, mask, 4)
    r2.backward()
    assert (lat.grad.permute(0, 2, 3, 1)[~mask] == 0).all() and lat.grad.abs().sum() > 0
    other = lat.detach().clone()
    other.permute(0, 2, 3, 1)[~mask] = 7.0
    z2 = z.clone()
    z2[~mask] = float("nan")
    assert float(height_r2(other, z2, mask, 4)) == pytest.approx(float(r2.detach()), abs=1e-12)


def test_too_few_registered_pixels_give_zero():
    lat, z, mask = _frames(4, 0.5)
    few = torch.zeros_like(mask)
    few[0, 0, :5] = True
    assert float(height_r2(lat, z, few, 4)) == 0.0


def test_heights_that_do_not_vary_explain_nothing():
    lat, z, mask = _frames(5, 0.5)
    r2 = height_r2(lat, torch.zeros_like(z), mask, 4)  # every pixel on the floor: constant features
    assert torch.isfinite(r2) and abs(float(r2)) < 1e-9


def _reference_within_cell_r2(latents, heights, mask, cells, bands) -> float:
    """1 - RSS(cell dummies + gamma(z)) / RSS(cell dummies): numpy lstsq with one intercept per cell."""
    y = latents.permute(0, 2, 3, 1)[mask].double().numpy()
    ids = np.unique(cells[mask].numpy(), return_inverse=True)[1]
    dummies = np.eye(ids.max() + 1)[ids]
    x = np.concatenate([height_features(heights[mask].double(), bands).numpy(), dummies], axis=1)

    def rss(a):
        return float(((y - a @ np.linalg.lstsq(a, y, rcond=None)[0]) ** 2).sum())
    return 1.0 - rss(x) / rss(dummies)


@pytest.mark.parametrize("share", [0.0, 0.6])
def test_within_cell_height_r2_equals_a_fit_with_one_intercept_per_cell(share):
    lat, z, mask = _frames(6, share)
    gen = torch.Generator().manual_seed(7)
    cells = torch.randint(0, 30, z.shape, generator=gen)
    lat = lat + 0.5 * torch.randn(30, lat.shape[1], generator=gen)[cells].permute(0, 3, 1, 2)  # per-cell offsets
    got = float(height_r2(lat, z, mask, 4, cells))
    assert got == pytest.approx(_reference_within_cell_r2(lat, z, mask, cells, 4), abs=1e-6)
    if share:  # the cells' offsets add to the pooled variance, not to the within-cell one
        assert float(height_r2(lat, z, mask, 4)) < got - 0.05


def test_latents_constant_within_each_cell_have_no_within_cell_height_share():
    lat, z, mask = _frames(8, 1.0)
    cells = torch.randint(0, 12, z.shape, generator=torch.Generator().manual_seed(9))
    per_cell = torch.randn(12, lat.shape[1], generator=torch.Generator().manual_seed(10))
    lat = per_cell[cells].permute(0, 3, 1, 2).contiguous()  # a function of the cell only
    assert abs(float(height_r2(lat, z, mask, 4, cells))) < 1e-9
