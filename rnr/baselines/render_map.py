"""What the rendering baselines localize against: a trained renderer and one scene's latent map."""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor

from rnr.mapping import GlobalMap
from rnr.rendering import MapRenderer


@dataclass
class RenderMap:
    """``renderer`` (frozen), map ``latents`` [D, U, V] float32 with origin corner ``origin_xy`` and ``cell_size``;
    ``observed`` [U, V] bool: cells the map has seen (``GlobalMap.N > 0``)."""

    renderer: MapRenderer
    latents: Tensor
    origin_xy: tuple[float, float]
    cell_size: float
    observed: Tensor

    def __post_init__(self) -> None:
        if self.latents.dim() != 3 or self.observed.shape != self.latents.shape[1:]:
            raise ValueError(f"RenderMap: latents [D, U, V] {tuple(self.latents.shape)} and observed [U, V] "
                             f"{tuple(self.observed.shape)} do not fit")
        self.latents = self.latents.detach().to(torch.float32)
        self.observed = self.observed.to(torch.bool)
        self.origin_xy = (float(self.origin_xy[0]), float(self.origin_xy[1]))
        self.cell_size = float(self.cell_size)
        self.renderer.requires_grad_(False)
        self.renderer.eval()

    @classmethod
    def from_global_map(cls, renderer: MapRenderer, gmap: GlobalMap) -> RenderMap:
        """The scene's RNR-Map++ ``gmap`` (M = S / N) rendered by ``renderer``."""
        with torch.no_grad():
            latents = gmap.latents()
        return cls(renderer, latents, gmap.grid.origin_xy, gmap.grid.cell_size, gmap.N > 0)

    def render(self, origins: Tensor, dirs: Tensor, z_scale: Tensor | None = None) -> dict[str, Tensor]:
        """``origins``, ``dirs`` [R, 3] (unit) -> dict(rgb [R, 3], depth [R], acc [R]); gradients flow to the rays."""
        return self.renderer.render_rays(self.latents, self.origin_xy, self.cell_size, origins.to(torch.float32),
                                         dirs.to(torch.float32), None if z_scale is None else z_scale.to(torch.float32))
