import dataclasses
import itertools
import math

import pytest
import torch

from rnr.config import MapConfig
from rnr.mapping.fusion import GlobalMap, MapConfigError, weighted_map
from rnr.mapping.registration import MapGrid, backproject_frames, register, registration_mask
from rnr.mapping.weights import pixel_weights

CFG = MapConfig(size=8, cell_size=0.5)
GRID = MapGrid(origin_xy=(-2.0, -2.0), size=8, cell_size=0.5)
D = 4


def frames(n=4, h=6, w=8, seed=0):
    """Random latents and logits with depth seen by cameras at 1.2 m turning on the spot: per frame
    (latents [1, D, h, w], logits [1, h, w], points [1, h, w, 3], depth [1, h, w])."""
    gen = torch.Generator().manual_seed(seed)
    K = torch.tensor([[8.0, 0.0, (w - 1) / 2], [0.0, 8.0, (h - 1) / 2], [0.0, 0.0, 1.0]])
    out = []
    for i in range(n):
        yaw = 2 * math.pi * i / n
        forward, right = [math.cos(yaw), math.sin(yaw), 0.0], [math.sin(yaw), -math.cos(yaw), 0.0]
        T = torch.eye(4)
        T[:3, :3] = torch.tensor([right, [0.0, 0.0, -1.0], forward]).T  # columns: camera x, y, z in the world
        T[:3, 3] = torch.tensor([0.1, -0.2, 1.2])
        depth = 0.5 + 2.5 * torch.rand(1, h, w, generator=gen)
        depth[0, 0, : i + 1] = 0.0
        out.append((torch.randn(1, D, h, w, generator=gen), torch.randn(1, h, w, generator=gen),
                    backproject_frames(depth, K, T[None]), depth))
    return out


def local_sums(frame, weight):
    latents, logits, pts, depth = frame
    beta = pixel_weights(logits if weight else None, registration_mask(pts, depth, GRID, CFG))
    return register(latents, beta, pts, depth, GRID, CFG), beta


def fused(order, data, weight):
    gmap = GlobalMap.empty(GRID, CFG, D, weight=weight, pe=False)
    for i in order:
        gmap.add(*local_sums(data[i], weight)[0])
    return gmap


def test_fusion_does_not_depend_on_the_order_of_the_frames():
    data = frames()
    first = fused(range(4), data, weight=True).latents()
    assert (first != 0).any()
    for order in itertools.permutations(range(4)):
        torch.testing.assert_close(fused(order, data, weight=True).latents(), first, atol=1e-6, rtol=0)


@pytest.mark.parametrize("weight", [True, False])
def test_the_global_map_is_the_weighted_average_of_all_registered_latents(weight):
    data = frames()
    gmap = fused(range(4), data, weight)
    sums, weights = {}, {}
    for frame in data:
        latents, _, pts, depth = frame
        _, beta = local_sums(frame, weight)
        mask = registration_mask(pts, depth, GRID, CFG)[0]
        for r, c in mask.nonzero().tolist():
            cell = GRID.cells(pts[0, r, c, :2])
            cell = (int(cell[0]), int(cell[1]))
            sums[cell] = sums.get(cell, 0) + beta[0, r, c] * latents[0, :, r, c]
            weights[cell] = weights.get(cell, 0) + beta[0, r, c]
            if not weight:
                assert beta[0, r, c] == 1  # so this is the plain mean of the cell's latents
    M = gmap.latents()
    assert len(sums) > 5
    for (u, v), s in sums.items():
        torch.testing.assert_close(M[:, u, v], s / weights[(u, v)], atol=1e-5, rtol=0)
        torch.testing.assert_close(gmap.mask[u, v], weights[(u, v)], atol=1e-5, rtol=1e-5)
    unobserved = torch.ones(8, 8, dtype=torch.bool)
    unobserved[tuple(torch.tensor(list(sums)).T)] = False
    assert (M[:, unobserved] == 0).all() and (gmap.mask[unobserved] == 0).all()


def test_weighted_map_is_zero_where_nothing_was_registered():
    S, N = torch.ones(2, 3, 4, 4), torch.zeros(2, 4, 4)
    N[0, 1, 2] = 4.0
    M = weighted_map(S, N)
    assert M[0, :, 1, 2].tolist() == [0.25] * 3
    assert M.count_nonzero() == 3 and torch.isfinite(M).all()


def test_save_and_load_round_trip_with_weights_only(tmp_path):
    gmap = fused(range(4), frames(), weight=True)
    torch.save(gmap.to_dict(), tmp_path / "map.pt")
    back = GlobalMap.from_dict(torch.load(tmp_path / "map.pt", weights_only=True), CFG, D, weight=True, pe=False)
    assert back.grid == GRID and back.cfg == CFG and (back.weight, back.pe) == (True, False)
    assert torch.equal(back.S, gmap.S) and torch.equal(back.N, gmap.N)
    assert torch.equal(back.latents(), gmap.latents())


def test_a_map_refuses_to_load_into_another_configuration(tmp_path):
    torch.save(fused(range(2), frames(n=2), weight=True).to_dict(), tmp_path / "map.pt")
    data = torch.load(tmp_path / "map.pt", weights_only=True)
    wrong = [
        ((CFG, D, False, False), "weight: saved True, expected False"),
        ((CFG, D, True, True), "pe: saved False, expected True"),
        ((CFG, 8, True, False), "latent_dim: saved 4, expected 8"),
        ((dataclasses.replace(CFG, cell_size=0.25), D, True, False), "cell_size: saved 0.5, expected 0.25"),
        ((dataclasses.replace(CFG, height_max=2.0), D, True, False), "height_max"),
    ]
    for (cfg, dim, weight, pe), message in wrong:
        with pytest.raises(MapConfigError, match=message):
            GlobalMap.from_dict(data, cfg, dim, weight=weight, pe=pe)


def test_adding_sums_of_another_shape_raises():
    gmap = GlobalMap.empty(GRID, CFG, D, weight=False, pe=False)
    with pytest.raises(ValueError, match="cannot add"):
        gmap.add(torch.zeros(D, 4, 4), torch.zeros(4, 4))
    with pytest.raises(MapConfigError, match="does not match"):
        GlobalMap.empty(MapGrid((0.0, 0.0), 16, 0.5), CFG, D, weight=False, pe=False)
