import torch

from rnr.rendering import (
    lookup_latents,
    lookup_latents_batched,
    lookup_latents_nearest,
    lookup_latents_nearest_reference,
    lookup_latents_normalised,
    lookup_latents_normalised_reference,
    lookup_latents_reference,
)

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


def _half_observed_map():
    latents = _map()
    latents[:, :3] = 0.0  # cells u < 3 unobserved
    return latents


def test_normalised_lookup_equals_its_reference_and_carries_the_observed_weight():
    latents, xy = _half_observed_map(), _points(400)
    fast = lookup_latents_normalised(latents, ORIGIN, S, xy)
    assert fast.shape == (400, 6)
    torch.testing.assert_close(fast, lookup_latents_normalised_reference(latents, ORIGIN, S, xy), atol=1e-12, rtol=0)
    mass = fast[:, -1]
    assert (mass >= 0).all() and (mass <= 1 + 1e-12).all() and (mass == 0).any() and (mass == 1).any()


def test_normalised_lookup_between_an_observed_and_an_empty_cell_is_the_observed_latent():
    """Between the centres of cells u = 2 (empty) and u = 3 (observed) the plain lookup fades the latent
    linearly, the normalised one keeps cell 3's latent and reports the fading as its weight."""
    latents = _half_observed_map()
    for share in (0.25, 0.5, 0.9):
        xy = torch.tensor([[ORIGIN[0] + (2.5 + share) * S, ORIGIN[1] + 1.5 * S]], dtype=torch.float64)
        plain = lookup_latents(latents, ORIGIN, S, xy)[0]
        out = lookup_latents_normalised(latents, ORIGIN, S, xy)[0]
        torch.testing.assert_close(plain, share * latents[:, 3, 1], atol=1e-12, rtol=0)
        torch.testing.assert_close(out[:-1], latents[:, 3, 1], atol=1e-12, rtol=0)
        assert abs(float(out[-1]) - share) < 1e-12
    far = torch.tensor([[ORIGIN[0] + 0.5 * S, ORIGIN[1] + 1.5 * S]], dtype=torch.float64)  # centre of empty cell 0
    assert torch.equal(lookup_latents_normalised(latents, ORIGIN, S, far), torch.zeros(1, 6, dtype=torch.float64))


def test_nearest_lookup_equals_its_reference_and_is_the_containing_cell():
    latents, xy = _map(), _points(400)
    fast = lookup_latents_nearest(latents, ORIGIN, S, xy)
    torch.testing.assert_close(fast, lookup_latents_nearest_reference(latents, ORIGIN, S, xy), atol=0, rtol=0)
    # a point just inside cell (u, v) = (2, 1)'s far corner still reads that cell, not its neighbour's
    corner = torch.tensor([[ORIGIN[0] + 3 * S - 1e-6, ORIGIN[1] + 2 * S - 1e-6]], dtype=torch.float64)
    torch.testing.assert_close(lookup_latents_nearest(latents, ORIGIN, S, corner)[0], latents[:, 2, 1])
    outside = torch.tensor([[ORIGIN[0] - 1e-6, ORIGIN[1]], [ORIGIN[0], ORIGIN[1] + 4 * S]], dtype=torch.float64)
    assert torch.equal(lookup_latents_nearest(latents, ORIGIN, S, outside), torch.zeros(2, 5, dtype=torch.float64))


def test_nearest_lookup_passes_gradients_to_the_cells_it_reads():
    latents = _map().requires_grad_(True)
    xy = torch.tensor([[ORIGIN[0] + 0.6 * S, ORIGIN[1] + 1.5 * S]], dtype=torch.float64)
    lookup_latents_nearest(latents, ORIGIN, S, xy).sum().backward()
    grad = latents.grad.abs().sum(dim=0)
    assert grad[0, 1] == 5 and grad.sum() == 5  # only cell (0, 1), once per channel
