import torch

from rnr.rendering import lookup_latents, lookup_latents_batched, lookup_latents_reference

ORIGIN, S = (-1.5, 2.25), 0.25


def _map(D=5, U=6, V=4, seed=0):
    return torch.randn(D, U, V, generator=torch.Generator().manual_seed(seed), dtype=torch.float64)


def _points(n, seed=1):
    g = torch.Generator().manual_seed(seed)
    # the map spans x in [-1.5, 0), y in [2.25, 3.25): draw a margin of a cell around it
    lo, hi = torch.tensor([-1.75, 2.0]), torch.tensor([0.25, 3.5])
    return (lo + (hi - lo) * torch.rand(n, 2, generator=g)).double()


def test_fast_lookup_equals_reference():
    latents, xy = _map(), _points(400)
    fast = lookup_latents(latents, ORIGIN, S, xy)
    assert fast.shape == (400, 5)
    assert torch.allclose(fast, lookup_latents_reference(latents, ORIGIN, S, xy), atol=1e-12)


def test_points_outside_get_zero_and_inside_nonzero():
    latents, xy = _map(), _points(400)
    g = (xy - torch.tensor(ORIGIN, dtype=torch.float64)) / S
    inside = (g[:, 0] >= 0) & (g[:, 0] < 6) & (g[:, 1] >= 0) & (g[:, 1] < 4)
    out = lookup_latents(latents, ORIGIN, S, xy)
    assert (~inside).sum() > 50 and inside.sum() > 50
    assert torch.equal(out[~inside], torch.zeros_like(out[~inside]))
    assert (out[inside].abs().sum(dim=-1) > 0).all()


def test_cell_centre_returns_that_cells_latent():
    latents = _map()
    u, v = torch.meshgrid(torch.arange(6), torch.arange(4), indexing="ij")
    centres = torch.stack([ORIGIN[0] + (u + 0.5) * S, ORIGIN[1] + (v + 0.5) * S], dim=-1).reshape(-1, 2).double()
    out = lookup_latents(latents, ORIGIN, S, centres)
    assert torch.allclose(out, latents.reshape(5, -1).T, rtol=0, atol=1e-12)


def test_midpoint_between_centres_is_the_mean():
    latents = _map()
    xy = torch.tensor([[ORIGIN[0] + 2.0 * S, ORIGIN[1] + 1.5 * S]], dtype=torch.float64)  # between u = 1 and 2
    assert torch.allclose(lookup_latents(latents, ORIGIN, S, xy)[0], 0.5 * (latents[:, 1, 1] + latents[:, 2, 1]))


def test_batched_lookup_matches_single_maps_and_has_gradients():
    maps = torch.stack([_map(seed=3), _map(seed=4)]).float().requires_grad_()
    origins = torch.tensor([ORIGIN, (-1.0, 2.0)])
    xy = torch.stack([_points(50, seed=5), _points(50, seed=6)]).float()
    out = lookup_latents_batched(maps, origins, S, xy)
    for b in range(2):
        assert torch.allclose(out[b], lookup_latents(maps[b], origins[b], S, xy[b]))
    out.sum().backward()
    assert maps.grad.abs().sum() > 0
