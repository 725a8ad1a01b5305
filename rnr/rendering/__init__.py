"""Rendering RNR-Maps: camera rays, latent lookup, the conditioned radiance field, volume compositing."""

from rnr.rendering.field import RadianceField, positional_encoding
from rnr.rendering.lookup import (
    lookup_latents,
    lookup_latents_batched,
    lookup_latents_nearest,
    lookup_latents_nearest_reference,
    lookup_latents_normalised,
    lookup_latents_normalised_reference,
    lookup_latents_reference,
)
from rnr.rendering.rays import camera_rays, surface_points
from rnr.rendering.renderer import MapRenderer
from rnr.rendering.volume import composite, sample_depths

__all__ = [
    "MapRenderer",
    "RadianceField",
    "camera_rays",
    "composite",
    "lookup_latents",
    "lookup_latents_batched",
    "lookup_latents_nearest",
    "lookup_latents_nearest_reference",
    "lookup_latents_normalised",
    "lookup_latents_normalised_reference",
    "lookup_latents_reference",
    "positional_encoding",
    "sample_depths",
    "surface_points",
]
