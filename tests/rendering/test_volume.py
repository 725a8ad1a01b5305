import torch

from rnr.rendering import composite, sample_depths


def test_single_opaque_sample_gives_its_depth_and_colour():
    t = sample_depths(0.1, 6.0, 16, 3, stratified=False)
    sigma = torch.zeros(3, 16)
    sigma[torch.arange(3), torch.tensor([2, 7, 15])] = 1e4
    rgb = torch.rand(3, 16, 3, generator=torch.Generator().manual_seed(0))
    out_rgb, depth, acc, weights = composite(sigma, rgb, t, far=6.0)
    idx = torch.tensor([2, 7, 15])
    assert torch.allclose(depth, t[torch.arange(3), idx])
    assert torch.allclose(out_rgb, rgb[torch.arange(3), idx])
    assert torch.allclose(acc, torch.ones(3))
    assert weights.shape == (3, 16)


def test_zero_density_is_transparent():
    t = sample_depths(0.5, 4.0, 8, 5, stratified=False)
    out_rgb, depth, acc, weights = composite(torch.zeros(5, 8), torch.rand(5, 8, 3), t, far=4.0)
    for x in (out_rgb, depth, acc, weights):
        assert torch.equal(x, torch.zeros_like(x))


def test_weights_sum_to_acc_at_most_one():
    g = torch.Generator().manual_seed(1)
    t = sample_depths(0.1, 6.0, 24, 64, stratified=True, generator=g)
    sigma = torch.rand(64, 24, generator=g) * torch.logspace(-2, 2, 64)[:, None]
    _, depth, acc, weights = composite(sigma, torch.rand(64, 24, 3, generator=g), t, far=6.0)
    assert torch.allclose(weights.sum(dim=-1), acc)
    assert (weights >= 0).all() and (acc <= 1.0 + 1e-6).all()
    assert acc[-1] > 0.99 and acc[0] < 0.5
    assert (depth <= 6.0 * acc + 1e-5).all()


def test_stratified_samples_stay_in_their_bins_and_are_reproducible():
    near, far, n = 0.1, 6.0, 24
    t = sample_depths(near, far, n, 500, stratified=True, generator=torch.Generator().manual_seed(7))
    edges = near + (far - near) * torch.arange(n + 1) / n
    assert (t >= edges[:-1] - 1e-6).all() and (t <= edges[1:] + 1e-6).all()
    assert (t >= near).all() and (t <= far).all()
    assert t.std(dim=0).min() > 0.05 * (far - near) / n  # really jittered, independently per ray
    again = sample_depths(near, far, n, 500, stratified=True, generator=torch.Generator().manual_seed(7))
    assert torch.equal(t, again)


def test_midpoints_without_stratification():
    t = sample_depths(1.0, 3.0, 4, 2, stratified=False)
    assert torch.allclose(t, torch.tensor([1.25, 1.75, 2.25, 2.75]).expand(2, 4))
