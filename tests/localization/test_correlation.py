"""FFT correlation against F.conv2d, and the correlation alone localizing a rotated crop of a map."""

import math

import numpy as np
import pytest
import torch
import torch.nn.functional as F

from rnr.localization.correlation import correlate_direct, correlate_fft, fft_size, key_spectrum, normalise_scores
from rnr.localization.query import camera_cell
from rnr.localization.rotation import rotate, rotation_angles, weighted_rotation


@pytest.mark.parametrize("U,V,w", [(24, 24, 8), (20, 31, 9), (7, 9, 12)])
def test_fft_equals_direct_conv2d(U, V, w):
    g = torch.Generator().manual_seed(U + w)
    Fk = torch.randn(3, U, V, generator=g)
    T = torch.randn(5, 3, w, w, generator=g)
    P = fft_size(max(U, V), w)
    fft = correlate_fft(key_spectrum(Fk, P), T, (U, V))
    direct = correlate_direct(Fk, T)
    assert fft.shape == direct.shape == (5, U, V)
    torch.testing.assert_close(fft, direct, atol=1e-4, rtol=1e-4)
    # batched templates [B, R, C, w, w]
    torch.testing.assert_close(correlate_fft(key_spectrum(Fk, P), T[None].expand(2, -1, -1, -1, -1), (U, V))[1],
                               direct, atol=1e-4, rtol=1e-4)


def test_the_camera_cell_lands_on_the_key_cell():
    w, U = 7, 15
    c = camera_cell(w)
    T = torch.zeros(1, 1, w, w)
    T[0, 0, c, c] = 1.0
    T[0, 0, c + 2, c - 1] = 1.0
    Fk = torch.zeros(1, U, U)
    Fk[0, 5, 9], Fk[0, 7, 8] = 1.0, 1.0  # the template's pattern with its camera cell at (5, 9)
    score = correlate_fft(key_spectrum(Fk, fft_size(U, w)), T, (U, U))[0]
    assert tuple(np.unravel_index(int(score.argmax()), score.shape)) == (5, 9)
    assert float(score[5, 9]) == pytest.approx(2.0, abs=1e-5)


def test_fft_size_avoids_wrap_around_and_is_smooth():
    for n, w in ((128, 32), (40, 32), (33, 7)):
        P = fft_size(n, w)
        assert P >= n + max(camera_cell(w), w - 1 - camera_cell(w))
        m = P
        for f in (2, 3, 5):
            while m % f == 0:
                m //= f
        assert m == 1


def test_identity_features_put_the_argmax_at_the_true_pose():
    """F_k = F_q = identity: an egocentric, partly observed crop of a smooth random latent map, taken at a known
    cell and yaw, is found there by the rotated-template correlation alone."""
    g = torch.Generator().manual_seed(3)
    D, U, w, R = 6, 40, 16, 36
    key = F.interpolate(torch.randn(1, D, U // 4, U // 4, generator=g), size=(U, U), mode="bilinear",
                        align_corners=False)[0]
    key = key / key.norm(dim=0, keepdim=True)
    c = camera_cell(w)
    for (u_true, v_true, r_true) in ((17, 22, 7), (21, 15, 30)):
        theta = float(rotation_angles(R)[r_true])
        # ego cell e sees the world cell (u, v) + Rot(theta) e
        du, dv = torch.meshgrid(torch.arange(w, dtype=torch.float64) - c, torch.arange(w, dtype=torch.float64) - c,
                                indexing="ij")
        uw = u_true + math.cos(theta) * du - math.sin(theta) * dv
        vw = v_true + math.sin(theta) * du + math.cos(theta) * dv
        grid = torch.stack([(2 * vw + 1) / U - 1, (2 * uw + 1) / U - 1], -1).float()[None]
        M_q = F.grid_sample(key[None], grid, mode="bilinear", align_corners=False)
        N_q = ((du > 0) & (dv.abs() <= du * 0.7)).float()[None]  # a view cone ahead of the camera
        M_q = M_q * N_q
        M_r, N_r = weighted_rotation(M_q, N_q, R)
        valid = (N_r > 0).float()
        scores = normalise_scores(correlate_fft(key_spectrum(key, fft_size(U, w)), M_r[0] * valid[0, :, None],
                                                (U, U)), valid[0])
        r, u, v = np.unravel_index(int(scores.argmax()), scores.shape)
        assert (r, u, v) == (r_true, u_true, v_true)
    assert rotate(torch.zeros(1, 1, w, w), R).shape == (1, R, 1, w, w)
