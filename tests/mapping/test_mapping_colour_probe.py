"""colour_r2: the share of colour variance a linear fit on the latents explains, against a NumPy reference."""

import numpy as np
import pytest
import torch

from rnr.mapping.colour_probe import colour_r2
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
