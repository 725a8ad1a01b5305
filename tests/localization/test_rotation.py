"""Rotations of query maps: grid_sample batch against the loop reference; eq. 8's weighted rotation."""

import math

import numpy as np
import pytest
import torch

from rnr.localization.query import camera_cell
from rnr.localization.rotation import (
    plain_rotation,
    rotate,
    rotate_queries,
    rotate_reference,
    rotation_angles,
    weighted_rotation,
)


def test_rotate_equals_the_loop_reference():
    g = torch.Generator().manual_seed(0)
    x = torch.randn(2, 3, 9, 9, generator=g)
    R = 8
    out = rotate(x, R)
    assert out.shape == (2, R, 3, 9, 9)
    for b in range(2):
        for r in range(R):
            ref = rotate_reference(x[b].double().numpy(), float(rotation_angles(R)[r]))
            np.testing.assert_allclose(out[b, r].numpy(), ref, atol=1e-5)


def test_rotation_r_is_the_hypothesis_camera_yaw_theta_r():
    w, R = 12, 4
    c = camera_cell(w)
    x = torch.zeros(1, 1, w, w)
    x[0, 0, c + 3, c] = 1.0  # 3 cells straight ahead of the camera (egocentric +x)
    out = rotate(x, R)[0, :, 0]
    # yaw 0: still +x; yaw 90 deg: the camera looks along +y; 180: -x; 270: -y
    for r, (du, dv) in enumerate([(3, 0), (0, 3), (-3, 0), (0, -3)]):
        assert float(out[r, c + du, c + dv]) == pytest.approx(1.0, abs=1e-5)
        assert float(out[r].sum()) == pytest.approx(1.0, abs=1e-5)
    assert float(out[:, c, c].abs().max()) < 1e-6


def test_weighted_rotation_is_eq_8():
    g = torch.Generator().manual_seed(1)
    M = torch.randn(1, 4, 10, 10, generator=g)
    N = torch.rand(1, 10, 10, generator=g) * (torch.rand(1, 10, 10, generator=g) > 0.4)
    M_r, N_r = weighted_rotation(M, N, 6)
    rot = rotate(torch.cat([M * N[:, None], N[:, None]], 1), 6)
    torch.testing.assert_close(N_r, rot[:, :, -1])
    valid = N_r > 0
    torch.testing.assert_close((M_r * N_r[:, :, None])[valid.unsqueeze(2).expand_as(M_r)],
                               rot[:, :, :-1][valid.unsqueeze(2).expand_as(M_r)], atol=1e-5, rtol=1e-4)
    assert (M_r[~valid.unsqueeze(2).expand_as(M_r)] == 0).all()


def test_weighted_rotation_keeps_a_constant_map_constant_but_plain_darkens_its_edges():
    w = 11
    M = torch.full((1, 2, w, w), 0.7)
    N = torch.zeros(1, w, w)
    N[0, 3:9, 4:10] = torch.linspace(0.1, 2.0, 36).view(6, 6)
    M = M * (N > 0)  # an observed patch (latents are 0 where nothing was seen)
    M_w, N_w = weighted_rotation(M, N, 9)
    valid = N_w > 0
    assert torch.allclose(M_w.permute(0, 1, 3, 4, 2)[valid], torch.tensor(0.7), atol=1e-5)
    M_p, N_p = plain_rotation(M, N, 9)
    assert torch.equal(N_p, N_w)
    assert float(M_p.permute(0, 1, 3, 4, 2)[valid].min()) < 0.5  # blended with the unobserved zeros


def test_rotate_queries_names_the_modes():
    M, N = torch.zeros(1, 2, 8, 8), torch.ones(1, 8, 8)
    assert rotate_queries(M, N, 4, "plain")[0].shape == rotate_queries(M, N, 4, "weighted")[0].shape == (1, 4, 2, 8, 8)
    with pytest.raises(ValueError, match="rotation"):
        rotate_queries(M, N, 4, "nearest")
    assert rotation_angles(36)[9].item() == pytest.approx(math.pi / 2)
