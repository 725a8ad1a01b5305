"""Positional encoding gamma(q) of each pixel's 3D position (eq. 5), the input I_t + gamma(q) of eq. 7.

What is encoded, and why.  The paper encodes "the world coordinate values of each pixel".  Raw world
x, y cannot be used: a query map (registered in the camera's own frame) and a key map have
different origins, so a latent that depended on absolute x, y would change with where a map happens
to start, and the correlation of query and key maps would compare unrelated codes.  What the 2D map
loses and the encoder can usefully add is (a) the height above the floor, which the projection onto
the ground plane throws away (the paper's motivation: roll, pitch and height changes in the real
world), and (b) where inside its cell a pixel lands, which lets the latents of one cell describe
its content at sub-cell resolution.  Both are invariant to moving a map's origin by whole cells,
and grids are snapped to multiples of the cell size (``grid_for_scene``), so

    q = (2 frac((x - x0) / s) - 1,  2 frac((y - y0) / s) - 1,  z / HEIGHT_SCALE_M)

with the in-cell fractions in [-1, 1) and the floor-relative height z (the world has the floor at
z = 0) scaled so that a room's height spans about [0, 1].  gamma is eq. 5 exactly as printed, with
no factor pi: for inputs in [-1, 1] the lowest band sin(q), cos(q) is then one-to-one, and the
highest band 2^(L-1) has a period of pi s / 2^L in x, y (1.2 cm for s = 0.25 m, L = 6).
"""

from __future__ import annotations

import torch
from torch import Tensor

HEIGHT_SCALE_M = 2.5
"""Floor-relative heights are divided by this before encoding (a room's height maps to about [0, 1])."""


def position_channels(bands: int) -> int:
    """Channels P of :func:`pixel_position_encoding`: 2 (sin, cos) x ``bands`` x 3 coordinates."""
    return 6 * bands


def gamma(x: Tensor, bands: int) -> Tensor:
    """Eq. 5: ``x`` [..., C] -> [..., 2 * bands * C].

    Channel order ``[sin(2^0 x), cos(2^0 x), sin(2^1 x), cos(2^1 x), ..., cos(2^(L-1) x)]``, each
    block holding the C channels of ``x``; no factor pi.
    """
    freqs = 2.0 ** torch.arange(bands, dtype=x.dtype, device=x.device)  # [L]
    xf = x.unsqueeze(-2) * freqs.unsqueeze(-1)  # [..., L, C]
    return torch.stack((torch.sin(xf), torch.cos(xf)), dim=-2).flatten(-3)  # [..., L, 2, C] -> [..., 2LC]


def gamma_channels_first(x: Tensor, bands: int) -> Tensor:
    """:func:`gamma` on channels-first images: ``x`` [B, C, H, W] -> [B, 2 * bands * C, H, W], the same
    values in the same channel order as ``gamma(x.permute(0, 2, 3, 1)).permute(0, 3, 1, 2)`` without
    the two layout copies."""
    freqs = 2.0 ** torch.arange(bands, dtype=x.dtype, device=x.device)
    xf = x.unsqueeze(1) * freqs.view(1, -1, 1, 1, 1)  # [B, L, C, H, W]
    return torch.stack((torch.sin(xf), torch.cos(xf)), dim=2).flatten(1, 3)  # [B, L, 2, C, H, W] -> [B, 2LC, H, W]


def pixel_position_encoding(points_world: Tensor, origin_xy: Tensor | tuple[float, float], cell_size: float,
                            bands: int, valid: Tensor | None = None) -> Tensor:
    """gamma of each pixel's in-cell position and floor-relative height (see the module docstring).

    ``points_world`` [B, H, W, 3] metres (z up, floor at 0); ``origin_xy`` [2] or [B, 2] the map
    origin corner (x0, y0); ``valid`` [B, H, W] bool (default: the finite points) ->
    [B, P, H, W] float32 with P = ``position_channels(bands)``, zeros at invalid pixels.
    The in-cell fraction is computed in float64 with the same floor as ``MapGrid.cells``, so a
    pixel's fraction and its cell always agree; gamma itself runs in float32, the precision of its
    result (float64 sin / cos took about a fifth of F_reg's time on a 2-core CPU).
    """
    b = points_world.shape[0]
    origin = torch.as_tensor(origin_xy, dtype=torch.float64, device=points_world.device).reshape(-1, 2, 1, 1)
    if origin.shape[0] not in (1, b):
        raise ValueError(f"origin_xy must be [2] or [{b}, 2], got {tuple(torch.as_tensor(origin_xy).shape)}")
    pts = points_world.detach().permute(0, 3, 1, 2).to(torch.float64)  # [B, 3, H, W]
    if valid is None:
        valid = torch.isfinite(pts).all(dim=1)
    rel = (pts[:, :2] - origin) / cell_size
    in_cell = 2.0 * (rel - torch.floor(rel)) - 1.0  # [B, 2, H, W] in [-1, 1)
    q = torch.cat((in_cell, pts[:, 2:] / HEIGHT_SCALE_M), dim=1)
    keep = valid.unsqueeze(1)
    q = torch.where(keep, q, 0.0).to(torch.float32)  # finite sin/cos before masking
    return gamma_channels_first(q, bands) * keep
