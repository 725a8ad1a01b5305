"""Volume rendering of an RNR-Map: rays -> samples -> map lookup -> radiance field -> compositing."""

from __future__ import annotations

import torch
from torch import nn

from rnr.config import RendererConfig
from rnr.rendering.field import RadianceField
from rnr.rendering.lookup import lookup_latents, lookup_latents_nearest, lookup_latents_normalised
from rnr.rendering.rays import camera_rays
from rnr.rendering.volume import composite, sample_depths

CHUNK_POINTS = 2**14
"""Default samples per chunk (rays x samples). On the 2-core CPU, chunks of 4096 rays were up to 2-3x
slower than ~16k samples: their activations are fresh mmaps that page-fault on every call."""


class MapRenderer(nn.Module):
    """Renders colour and depth of rays from one map ``[D, U, V]``; differentiable w.r.t. the map latents.

    Samples: ``cfg.samples`` uniform bins of distance ``[cfg.near, cfg.far]`` along each unit ray.
    ``cfg.lookup == "normalised"``: the field gets ``latent_dim + 1`` inputs (the latent over observed
    neighbours and their weight, :func:`rnr.rendering.lookup.lookup_latents_normalised`); ``"nearest"``: the latent of
    the cell that contains the sample (:func:`rnr.rendering.lookup.lookup_latents_nearest`).
    """

    def __init__(self, cfg: RendererConfig, latent_dim: int):
        super().__init__()
        self.cfg = cfg
        self.normalised = cfg.lookup == "normalised"
        self.field = RadianceField(cfg, latent_dim + (1 if self.normalised else 0))

    def field_latent(self, map_latents: torch.Tensor, origin: torch.Tensor, cell_size: float,
                     xy: torch.Tensor) -> torch.Tensor:
        """The field's conditioning at ground points ``xy`` [N, 2] -> [N, D] (bilinear, nearest) or [N, D + 1]
        (normalised; the observed weight divided by the field's latent gain, so the FiLM layers see it in [0, 1])."""
        if self.cfg.lookup == "nearest":
            return lookup_latents_nearest(map_latents, origin, cell_size, xy)
        if not self.normalised:
            return lookup_latents(map_latents, origin, cell_size, xy)
        latent = lookup_latents_normalised(map_latents, origin, cell_size, xy)
        return torch.cat([latent[:, :-1], latent[:, -1:] / self.field.latent_gain], dim=-1)

    def render_rays(self, map_latents: torch.Tensor, origin_xy, cell_size: float, origins: torch.Tensor,
                    dirs: torch.Tensor, z_scale: torch.Tensor | None = None, stratified: bool = False,
                    generator: torch.Generator | None = None, chunk: int | None = None,
                    with_weights: bool = False) -> dict[str, torch.Tensor]:
        """``map_latents`` [D, U, V] with origin corner ``origin_xy`` (x0, y0) and ``cell_size``; ``origins``,
        ``dirs`` [R, 3] (unit), optional ``z_scale`` [R] -> dict(``rgb`` [R, 3], ``depth`` [R], ``acc`` [R]), and with
        ``with_weights`` also each sample's compositing weight ``weights`` [R, n] and its distance along the ray
        ``t`` [R, n] (training's free-space term).

        ``depth`` is the z-depth when ``z_scale`` is given, else the distance along the ray. Rays are
        processed ``chunk`` at a time (default ``CHUNK_POINTS // samples``); this bounds memory under
        ``no_grad``, while with autograd every chunk's graph is kept, so the caller sizes its ray batch.
        ``stratified`` jitters the samples (training).
        """
        chunk = chunk or max(1, CHUNK_POINTS // self.cfg.samples)
        origin = torch.as_tensor(origin_xy, dtype=origins.dtype, device=origins.device)
        parts = [self._render_chunk(map_latents, origin, cell_size, origins[i:i + chunk], dirs[i:i + chunk],
                                    stratified, generator)
                 for i in range(0, origins.shape[0], chunk)]
        keys = ("rgb", "depth", "acc", "weights", "t") if with_weights else ("rgb", "depth", "acc")
        out = {key: torch.cat([p[key] for p in parts]) for key in keys}
        if z_scale is not None:
            out["depth"] = out["depth"] * z_scale
        return out

    def _render_chunk(self, map_latents: torch.Tensor, origin: torch.Tensor, cell_size: float,
                      origins: torch.Tensor, dirs: torch.Tensor, stratified: bool,
                      generator: torch.Generator | None) -> dict[str, torch.Tensor]:
        cfg = self.cfg
        R, n = origins.shape[0], cfg.samples
        t = sample_depths(cfg.near, cfg.far, n, R, stratified, generator, device=origins.device).to(origins.dtype)
        pts = (origins[:, None, :] + t[..., None] * dirs[:, None, :]).reshape(R * n, 3)
        latent = self.field_latent(map_latents, origin, cell_size, pts[:, :2])
        sigma, radiance = self.field(latent, (pts[:, :2] - origin) / cell_size, pts[:, 2])
        radiance, depth, acc, weights = composite(sigma.view(R, n), radiance.view(R, n, -1), t, cfg.far)
        return {"rgb": self.field.decode(radiance), "depth": depth, "acc": acc, "weights": weights, "t": t}

    def colour_at(self, map_latents: torch.Tensor, origin_xy, cell_size: float, points: torch.Tensor) -> torch.Tensor:
        """The field's colour at world ``points`` [N, 3] (no compositing) -> rgb [N, 3]; differentiable.

        Training supervises it at the sensor's surface points (``train_autoencoder.surface_colour_weight``)."""
        origin = torch.as_tensor(origin_xy, dtype=points.dtype, device=points.device)
        latent = self.field_latent(map_latents, origin, cell_size, points[:, :2])
        return self.field.decode(self.field(latent, (points[:, :2] - origin) / cell_size, points[:, 2])[1])

    @torch.no_grad()
    def render_image(self, map_latents: torch.Tensor, origin_xy, cell_size: float, K: torch.Tensor,
                     T_wc: torch.Tensor, H: int, W: int, chunk: int | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        """Evaluation render (bin midpoints, no grad): ``K`` [3, 3], ``T_wc`` [4, 4] -> (rgb [H, W, 3], depth [H, W]).

        ``depth`` is the camera z-depth.
        """
        origins, dirs, z_scale = camera_rays(K, T_wc, H, W)
        dtype = map_latents.dtype
        out = self.render_rays(map_latents, origin_xy, cell_size, origins.to(dtype), dirs.to(dtype),
                               z_scale.to(dtype), chunk=chunk)
        return out["rgb"].view(H, W, 3), out["depth"].view(H, W)
