"""LocalizationNet: the cropped key side equals the whole map's, FFT equals direct, a proper log heatmap."""

import dataclasses
import math

import pytest
import torch

from rnr.config import LocalizerConfig
from rnr.localization.net import LocalizationNet, search_area

TINY = LocalizerConfig(window=12, rotations=8, feature_dim=4, unet_width=4, unet_levels=2, head_width=2)


def _key(U=64, seed=0, D=5):
    g = torch.Generator().manual_seed(seed)
    M = torch.randn(D, U, U, generator=g)
    N = torch.zeros(U, U)
    N[30:44, 35:47] = torch.rand(14, 12, generator=g)  # one observed room, not on the pooling grid
    N[36:40, 38:42] = 0.0  # a hole in it
    return M * (N > 0), N


def _query(seed=1, D=5, w=12, b=2):
    g = torch.Generator().manual_seed(seed)
    N = torch.rand(b, w, w, generator=g) * (torch.rand(b, w, w, generator=g) > 0.5)
    return torch.randn(b, D, w, w, generator=g) * (N > 0)[:, None], N


@pytest.mark.parametrize("rotation", ["plain", "weighted"])
def test_cropped_key_features_equal_the_whole_map(rotation):
    torch.manual_seed(0)
    net = LocalizationNet(TINY, 5, rotation)
    M, N = _key()
    with torch.no_grad():
        key = net.key_map(M, N, (1.0, -2.0), 0.25)
        whole = net.key_features(M, N)
    u0, v0, h, w = key.box
    assert (u0, v0, h, w) == (30, 35, 14, 12)
    torch.testing.assert_close(key.features, whole[:, u0:u0 + h, v0:v0 + w], atol=1e-5, rtol=1e-5)
    assert whole[:, (N == 0)].abs().max() == 0  # features are zero where nothing was observed


@pytest.mark.parametrize("rotate_features", [True, False])
def test_heatmap_is_a_joint_log_softmax_masked_outside_the_search_area(rotate_features):
    torch.manual_seed(0)
    net = LocalizationNet(dataclasses.replace(TINY, rotate_features=rotate_features), 5, "weighted")
    M, N = _key()
    M_q, N_q = _query()
    with torch.no_grad():
        key = net.key_map(M, N, (0.0, 0.0), 0.25)
        lp = net(key, M_q, N_q)
        ref = net(key, M_q, N_q, direct=True)
        single = net(key, M_q[1:], N_q[1:])
    assert lp.shape == (2, 8, 64, 64) and lp.dtype == torch.float32
    torch.testing.assert_close(lp[torch.isfinite(ref)], ref[torch.isfinite(ref)], atol=1e-4, rtol=1e-4)
    assert torch.equal(torch.isfinite(lp), torch.isfinite(ref))
    torch.testing.assert_close(torch.logsumexp(lp.flatten(1), 1), torch.zeros(2), atol=1e-5, rtol=0)
    area = search_area(N)
    assert torch.isinf(lp[:, :, ~area]).all() and torch.isfinite(lp[:, :, area]).all()
    assert bool(area[37, 40])  # the hole inside the room stays searchable
    torch.testing.assert_close(single[0], lp[1], atol=1e-5, rtol=1e-5)


def test_gradients_reach_every_network():
    torch.manual_seed(0)
    net = LocalizationNet(TINY, 5, "plain")
    M, N = _key()
    M_q, N_q = _query()
    lp = net(net.key_map(M, N, (0.0, 0.0), 0.25), M_q, N_q)
    (-lp[:, 3, 35, 40].sum()).backward()
    for name in ("f_k", "f_q", "f_e"):
        grads = [p.grad for p in getattr(net, name).parameters()]
        assert all(g is not None and torch.isfinite(g).all() for g in grads) and any(g.abs().sum() > 0 for g in grads)


def test_bad_inputs_are_rejected():
    net = LocalizationNet(TINY, 5, "weighted")
    with pytest.raises(ValueError, match="rotation"):
        LocalizationNet(TINY, 5, "nearest")
    with pytest.raises(ValueError, match="D=5"):
        net.key_map(torch.zeros(4, 16, 16), torch.ones(16, 16), (0.0, 0.0), 0.25)
    with pytest.raises(ValueError, match="no observed cell"):
        net.key_map(torch.zeros(5, 16, 16), torch.zeros(16, 16), (0.0, 0.0), 0.25)
    assert math.isfinite(float(net.score_scale.detach()))
