"""F_k and F_q: small U-Nets from map latents plus an observed-mask channel to the correlated features.

``levels`` down-sampling steps (2x2 max-pool), two 3x3 convs with leaky ReLU per level, channels
``width * 2^level``; bilinear up-sampling to the skip's exact size, concatenation, two 3x3 convs; a 1x1
output conv.  No batch normalisation, so a map's features do not depend on the rest of a batch.
Any input size works (odd sizes are pooled with floor and up-sampled back to the exact size).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor, nn


def _double_conv(c_in: int, c_out: int) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(c_in, c_out, 3, padding=1), nn.LeakyReLU(0.1),
                         nn.Conv2d(c_out, c_out, 3, padding=1), nn.LeakyReLU(0.1))


class UNet(nn.Module):
    """[B, in_channels, H, W] -> [B, out_channels, H, W]."""

    def __init__(self, in_channels: int, out_channels: int, width: int, levels: int):
        super().__init__()
        if levels < 1:
            raise ValueError(f"UNet needs at least one level, got {levels}")
        self.levels = levels
        chans = [width * 2 ** i for i in range(levels + 1)]
        self.down = nn.ModuleList([_double_conv(in_channels, chans[0])] +
                                  [_double_conv(chans[i - 1], chans[i]) for i in range(1, levels + 1)])
        self.up = nn.ModuleList([_double_conv(chans[i + 1] + chans[i], chans[i]) for i in reversed(range(levels))])
        self.out = nn.Conv2d(chans[0], out_channels, 1)

    @property
    def receptive_radius(self) -> int:
        """Cells from an output cell to the farthest input cell it depends on (two 3x3 convs, a 2x2 pool and a
        bilinear up-sampling per level); a crop with this margin, aligned to ``alignment``, gives the same
        features as the whole map inside it."""
        down = sum(2 * 2 ** i + 2 ** i for i in range(self.levels)) + 2 * 2 ** self.levels
        up = sum(2 ** (i + 1) + 2 * 2 ** i for i in range(self.levels))
        return down + up

    @property
    def alignment(self) -> int:
        """Crops must start at multiples of this (the pooling grid) to reproduce the whole map's features."""
        return 2 ** self.levels

    def forward(self, x: Tensor) -> Tensor:
        skips = []
        for i, block in enumerate(self.down):
            if i > 0:
                skips.append(x)
                x = F.max_pool2d(x, 2)
            x = block(x)
        for block in self.up:
            skip = skips.pop()
            x = F.interpolate(x, size=skip.shape[-2:], mode="bilinear", align_corners=False)
            x = block(torch.cat([x, skip], dim=1))
        return self.out(x)
