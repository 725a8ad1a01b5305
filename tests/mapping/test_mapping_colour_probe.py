"""colour_r2 / colour_share: the share of colour variance a linear (or ridge) fit on the latents explains,
against NumPy references, and the ridge share's gradient (what colour_retention trains on)."""

import numpy as np
import pytest
import torch

from rnr.mapping.colour_probe import colour_r2, colour_share
from rnr.mapping.height_share import group_means


def _batch(seed: int, colour_from_latents: bool):
    g = torch.Generator().manual_seed(seed)
    latents = torch.randn(2, 8, 12, 10, generator=g)
    if colour_from_latents:
        rgb = torch.einsum("cd,bdhw->bchw", torch.randn(3, 8, generator=g), latents) + 0.3
    else:
        rgb = torch.rand(2, 3, 12, 10, generator=g)
    mask = torch.rand(2, 12, 10, generator=g) > 0.2
    cells = torch.randint(0, 40, (2, 12, 10), generator=g)
    return latents, rgb, mask, cells


def _reference(latents, rgb, mask):
    """R^2 of np.linalg.lstsq with an intercept, over the masked pixels."""
    x = latents.permute(0, 2, 3, 1)[mask].double().numpy()
    y = rgb.permute(0, 2, 3, 1)[mask].double().numpy()
    a = np.hstack([x, np.ones((len(x), 1))])
    coef, *_ = np.linalg.lstsq(a, y, rcond=None)
    resid = y - a @ coef
    return 1.0 - (resid ** 2).sum() / ((y - y.mean(0)) ** 2).sum()


def test_colour_that_is_linear_in_the_latents_is_explained_in_full():
    latents, rgb, mask, cells = _batch(0, colour_from_latents=True)
    assert colour_r2(latents, rgb, mask) == pytest.approx(1.0, abs=1e-9)
    assert colour_r2(latents, rgb, mask, cells) == pytest.approx(1.0, abs=1e-9)  # means of a linear map


def test_equals_least_squares_reference_and_independent_colour_explains_little():
    latents, rgb, mask, _ = _batch(1, colour_from_latents=False)
    r2 = colour_r2(latents, rgb, mask)
    assert r2 == pytest.approx(_reference(latents, rgb, mask), abs=1e-9)
    assert 0.0 <= r2 < 0.1  # 8 features on ~190 samples of noise: about 8 / 190


def test_cells_fit_their_mean_latents_to_their_mean_colours():
    latents, rgb, mask, cells = _batch(2, colour_from_latents=False)
    lat = latents.permute(0, 2, 3, 1)[mask].double()
    col = rgb.permute(0, 2, 3, 1)[mask].double()
    ids = cells[mask]
    means_lat, means_col = group_means(lat, ids)[0], group_means(col, ids)[0]
    first = int(torch.unique(ids)[0])
    assert torch.allclose(means_lat[0], lat[ids == first].mean(0))
    n = means_lat.shape[0]
    as_pixels = colour_r2(means_lat.T.reshape(1, 8, n, 1), means_col.T.reshape(1, 3, n, 1),
                          torch.ones(1, n, 1, dtype=torch.bool))
    assert colour_r2(latents, rgb, mask, cells) == pytest.approx(as_pixels, abs=1e-12)


def test_too_few_samples_give_zero():
    latents, rgb, mask, _ = _batch(3, colour_from_latents=True)
    few = torch.zeros_like(mask)
    few[0, 0, :5] = True
    assert colour_r2(latents, rgb, few) == 0.0


def _ridge_reference(latents, rgb, mask, ridge):
    """Explained share of a ridge fit on centred data, penalty ridge x mean latent variance, in NumPy."""
    x = latents.permute(0, 2, 3, 1)[mask].double().numpy()
    y = rgb.permute(0, 2, 3, 1)[mask].double().numpy()
    x, y = x - x.mean(0), y - y.mean(0)
    n, d = x.shape
    cxx, cxy = x.T @ x / n, x.T @ y / n
    coef = np.linalg.solve(cxx + ridge * np.trace(cxx) / d * np.eye(d), cxy)
    return float((cxy * coef).sum() / ((y ** 2).sum() / n))


@pytest.mark.parametrize("linear", [True, False])
def test_ridge_share_equals_its_reference_and_tends_to_least_squares(linear):
    latents, rgb, mask, _ = _batch(4, colour_from_latents=linear)
    ridged = float(colour_share(latents, rgb, mask, ridge=1e-2))
    assert ridged == pytest.approx(_ridge_reference(latents, rgb, mask, 1e-2), abs=1e-12)
    assert ridged < colour_r2(latents, rgb, mask)  # shrinkage explains less
    assert float(colour_share(latents, rgb, mask, ridge=1e-9)) == pytest.approx(colour_r2(latents, rgb, mask), abs=1e-6)


def test_ridge_share_gradient_matches_finite_differences_and_raises_the_share():
    """The gradient is finite and a step along it explains more colour (what the penalty asks of an encoder)."""
    latents, rgb, mask, _ = _batch(5, colour_from_latents=False)
    latents = latents.double().requires_grad_(True)
    share = colour_share(latents, rgb, mask, ridge=1e-3)
    (grad,) = torch.autograd.grad(share, latents)
    assert torch.isfinite(grad).all() and float(grad[~mask.unsqueeze(1).expand_as(grad)].abs().max()) == 0.0
    direction = torch.randn(latents.shape, generator=torch.Generator().manual_seed(6), dtype=torch.float64)
    eps = 1e-6
    with torch.no_grad():
        numeric = (colour_share(latents + eps * direction, rgb, mask, ridge=1e-3)
                   - colour_share(latents - eps * direction, rgb, mask, ridge=1e-3)) / (2 * eps)
        assert float((grad * direction).sum()) == pytest.approx(float(numeric), rel=1e-5)
        stepped = colour_share(latents + 0.5 * grad / grad.norm() * latents.norm(), rgb, mask, ridge=1e-3)
    assert float(stepped) > float(share.detach())
