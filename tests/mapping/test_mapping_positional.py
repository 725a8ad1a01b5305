import math

import torch

from rnr.mapping.positional import (
    HEIGHT_SCALE_M,
    gamma,
    gamma_channels_first,
    pixel_position_encoding,
    position_channels,
)

S = 0.25  # cell size


def test_gamma_matches_eq5():
    x = torch.randn(4, 3, dtype=torch.float64)
    out = gamma(x, bands=5)
    assert out.shape == (4, 2 * 5 * 3)
    for k in range(5):
        for c in range(3):
            torch.testing.assert_close(out[:, 6 * k + c], torch.sin(2.0**k * x[:, c]))
            torch.testing.assert_close(out[:, 6 * k + 3 + c], torch.cos(2.0**k * x[:, c]))


def test_gamma_channels_first_is_gamma_in_the_other_layout_bit_for_bit():
    g = torch.Generator().manual_seed(4)
    for dtype in (torch.float32, torch.float64):
        x = (torch.rand(2, 3, 11, 13, generator=g, dtype=torch.float64) * 2 - 1).to(dtype)
        fast = gamma_channels_first(x, 6)
        assert fast.shape == (2, 36, 11, 13) and fast.is_contiguous()
        assert torch.equal(fast, gamma(x.permute(0, 2, 3, 1), 6).permute(0, 3, 1, 2))


def points_inside_cells(gen, b=2, h=5, w=6):
    """World points at random cells with in-cell fractions away from the cell borders."""
    cells = torch.randint(-20, 20, (b, h, w, 2), generator=gen).double()
    frac = 0.05 + 0.9 * torch.rand(b, h, w, 2, generator=gen, dtype=torch.float64)
    z = 2.8 * torch.rand(b, h, w, 1, generator=gen, dtype=torch.float64)
    return torch.cat(((cells + frac) * S, z), dim=-1)


def test_encodes_in_cell_position_and_height_with_zeros_at_invalid_pixels():
    gen = torch.Generator().manual_seed(0)
    pts = points_inside_cells(gen)
    valid = torch.rand(2, 5, 6, generator=gen) > 0.3
    pe = pixel_position_encoding(pts, (-1.0, 0.5), S, bands=3, valid=valid)
    assert pe.shape == (2, position_channels(3), 5, 6) and pe.dtype == torch.float32
    rel = (pts[..., :2] - torch.tensor([-1.0, 0.5], dtype=torch.float64)) / S
    q = torch.cat((2 * (rel - rel.floor()) - 1, pts[..., 2:] / HEIGHT_SCALE_M), dim=-1)
    expected = gamma(q, 3).permute(0, 3, 1, 2).float()
    v = valid.unsqueeze(1).expand_as(pe)
    torch.testing.assert_close(pe[v], expected[v])
    assert (pe[~v] == 0).all()
    # the lowest band's sin of the in-cell coordinates lies in sin([-1, 1))
    assert pe[:, :2].abs().max() <= math.sin(1.0) + 1e-6


def test_invariant_to_shifting_the_origin_by_whole_cells():
    gen = torch.Generator().manual_seed(1)
    pts = points_inside_cells(gen)
    base = pixel_position_encoding(pts, (-16.0, -16.0), S, bands=6)
    shifted = pixel_position_encoding(pts, (-16.0 + 7 * S, -16.0 - 3 * S), S, bands=6)
    per_frame = pixel_position_encoding(pts, torch.tensor([[-16.0 + S, -16.0], [-16.0 - 9 * S, -16.0 + 2 * S]]), S, 6)
    torch.testing.assert_close(shifted, base, atol=1e-5, rtol=0)
    torch.testing.assert_close(per_frame, base, atol=1e-5, rtol=0)
    # a shift by a fraction of a cell changes the encoding
    assert (pixel_position_encoding(pts, (-16.0 + S / 3, -16.0), S, 6) - base).abs().max() > 0.1


def test_invariant_to_moving_the_scene_and_origin_together_by_whole_cells():
    gen = torch.Generator().manual_seed(2)
    pts = points_inside_cells(gen)
    move = torch.tensor([5 * S, -11 * S, 0.0], dtype=torch.float64)
    base = pixel_position_encoding(pts, (-8.0, 4.0), S, bands=6)
    moved = pixel_position_encoding(pts + move, (-8.0 + 5 * S, 4.0 - 11 * S), S, bands=6)
    torch.testing.assert_close(moved, base, atol=1e-5, rtol=0)
    # moving the scene alone by whole cells leaves the encoding too (only height and in-cell position count) ...
    torch.testing.assert_close(pixel_position_encoding(pts + move, (-8.0, 4.0), S, 6), base, atol=1e-5, rtol=0)
    # ... but height does count
    lifted = pts + torch.tensor([0.0, 0.0, 0.3], dtype=torch.float64)
    assert (pixel_position_encoding(lifted, (-8.0, 4.0), S, 6) - base).abs().max() > 0.1


def test_gamma_gives_the_same_bits_on_one_and_two_threads():
    """gamma's values do not depend on the thread count (MKL's vector math is warmed up at import,
    rnr/determinism.py), and they are eq. 5's plain sin/cos."""
    g = torch.Generator().manual_seed(0)
    q = torch.rand(4, 50, 60, 3, generator=g, dtype=torch.float64) * 2 - 1
    threads = torch.get_num_threads()
    try:
        torch.set_num_threads(1)
        reference = gamma(q, 6)
        reference32 = gamma_channels_first(q.float().permute(0, 3, 1, 2), 6)  # what F_reg computes
        torch.set_num_threads(2)
        assert torch.equal(gamma(q, 6), reference)
        assert torch.equal(gamma_channels_first(q.float().permute(0, 3, 1, 2), 6), reference32)
    finally:
        torch.set_num_threads(threads)
    freqs = 2.0 ** torch.arange(6, dtype=torch.float64)
    xf = q.unsqueeze(-2) * freqs.unsqueeze(-1)
    torch.testing.assert_close(reference, torch.stack((torch.sin(xf), torch.cos(xf)), -2).flatten(-3),
                               rtol=0, atol=1e-15)
