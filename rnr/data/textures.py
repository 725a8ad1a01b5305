"""Surface appearance of the synthetic scenes: a mip-mapped bank of scikit-image's bundled
photographs and textures, and per-surface materials (which texture, world-space texture mapping,
colour jitter) drawn per role (wall, floor, wood, fabric, picture, ...).

A material maps a surface point with in-face world coordinates ``(u, v)`` (metres) to texel
``(col, row) = (u * su + ou, v * sv + ov)`` of texture ``tex``, repeated by mirroring, and its colour
to ``texel * gain + bias`` (per channel).  Grey textures are tinted through ``gain``/``bias``:
``tint * (BRIGHT + contrast * (texel - mean))``.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import cv2
import numpy as np

TEX_SIZE = 256  # texels per side of every source image, resized
TILE_BITS = 9
TILE = 1 << TILE_BITS  # the stored tile: the image and its mirror images, 2 x 2 (seamless repeat), at level 0
TEX_LEVELS = 7  # mip levels of the tile: 512 .. 8
_OFFSET = TILE * 256  # a multiple of the repeat period that keeps texel coordinates positive
BRIGHT = 215.0  # grey level of a textured surface of tint 1 before shading

# skimage.data images bundled with scikit-image (no download); grouped by what they look like
TEXTURES = ("brick", "grass", "gravel", "checkerboard", "cell", "moon", "text", "page", "microaneurysms")
PHOTOS = ("astronaut", "chelsea", "coffee", "rocket", "cat", "camera", "clock", "coins", "colorwheel",
          "hubble_deep_field", "immunohistochemistry", "retina", "logo")


@dataclass(frozen=True)
class TextureBank:
    """All textures with their mip pyramids, flattened.

    ``texels`` [T_total] uint32, RGB packed little-endian (view as uint8 [T_total, 4]: R, G, B, 0);
    texel (row, col) of the tile of texture ``t`` at level ``l`` is ``texels[base[t, l] + row * (TILE >> l) + col]``;
    the tile's top-left quarter is the source image.
    ``names`` [T]; ``aspect`` [T] is the source image's width / height; ``mean`` [T] its mean grey value.
    """

    names: tuple[str, ...]
    texels: np.ndarray
    base: np.ndarray
    aspect: np.ndarray
    mean: np.ndarray

    def index(self, name: str) -> int:
        return self.names.index(name)


def _load(name: str) -> np.ndarray:
    import skimage.data

    img = np.asarray(getattr(skimage.data, name)())
    if img.dtype == bool:
        img = img.astype(np.uint8) * 255
    if img.ndim == 2:
        img = np.repeat(img[:, :, None], 3, axis=2)
    if img.shape[2] == 4:  # composite on white
        alpha = img[:, :, 3:].astype(np.float32) / 255
        img = (img[:, :, :3] * alpha + 255 * (1 - alpha)).astype(np.uint8)
    return np.ascontiguousarray(img[:, :, :3])


@functools.cache
def texture_bank() -> TextureBank:
    """The bank of every bundled image in :data:`TEXTURES` and :data:`PHOTOS` (built once per process)."""
    names = TEXTURES + PHOTOS
    chunks, base, aspect, mean, offset = [], np.zeros((len(names), TEX_LEVELS), np.int64), [], [], 0
    for t, name in enumerate(names):
        img = _load(name)
        aspect.append(img.shape[1] / img.shape[0])
        mean.append(img.mean())
        level = cv2.resize(img, (TEX_SIZE, TEX_SIZE), interpolation=cv2.INTER_AREA)
        level = np.concatenate([level, level[:, ::-1]], axis=1)
        level = np.concatenate([level, level[::-1]], axis=0)
        for lv in range(TEX_LEVELS):
            if lv:
                level = cv2.resize(level, (TILE >> lv, TILE >> lv), interpolation=cv2.INTER_AREA)
            base[t, lv] = offset
            chunks.append(level.reshape(-1, 3))
            offset += level.shape[0] * level.shape[1]
    rgb = np.concatenate(chunks)
    texels = np.zeros((len(rgb), 4), np.uint8)
    texels[:, :3] = rgb
    texels = texels.view("<u4").reshape(-1)
    texels.setflags(write=False)
    base.setflags(write=False)
    return TextureBank(names, texels, base, np.asarray(aspect, np.float32), np.asarray(mean, np.float32))


@dataclass
class Materials:
    """A growing table of materials; ``add`` returns the new material's id.

    Arrays (after :meth:`arrays`): ``tex`` [M] int, ``su, sv, ou, ov`` [M] float32 (texels per metre
    and texel offsets), ``gain, bias`` [M, 3] float32, ``banded`` [M] bool (walls: skirting and rail
    replace the material by height).
    """

    bank: TextureBank = field(default_factory=texture_bank)
    rows: list[tuple] = field(default_factory=list)

    def add(self, tex: int, su: float, sv: float, ou: float, ov: float, gain, bias, banded: bool = False) -> int:
        self.rows.append((tex, su, sv, ou % TILE + _OFFSET, ov % TILE + _OFFSET,
                          tuple(gain), tuple(bias), banded))
        return len(self.rows) - 1

    def arrays(self) -> dict[str, np.ndarray]:
        cols = list(zip(*self.rows, strict=True))
        return {"tex": np.asarray(cols[0], np.int64), "su": np.asarray(cols[1], np.float32),
                "sv": np.asarray(cols[2], np.float32), "ou": np.asarray(cols[3], np.float32),
                "ov": np.asarray(cols[4], np.float32), "gain": np.asarray(cols[5], np.float32),
                "bias": np.asarray(cols[6], np.float32), "banded": np.asarray(cols[7], bool)}

    def textured(self, rng: np.random.Generator, names: tuple[str, ...], tile_m: tuple[float, float],
                 tint: np.ndarray, contrast: tuple[float, float], banded: bool = False) -> int:
        """A material showing a random crop of one of ``names``, tiled every ``tile_m`` metres (range),
        tinted by ``tint`` [3] (0..1) with a contrast drawn from ``contrast``."""
        tex = self.bank.index(str(rng.choice(names)))
        s = TEX_SIZE / rng.uniform(*tile_m)
        k = rng.uniform(*contrast)
        tint = np.clip(np.asarray(tint) * rng.uniform(0.92, 1.08, 3), 0, 1.2)
        return self.add(tex, s * rng.choice([-1, 1]), -s, rng.uniform(0, TILE), rng.uniform(0, TILE), tint * k,
                        tint * (BRIGHT - k * self.bank.mean[tex]), banded)

    def picture(self, rng: np.random.Generator, tex: int, u0: float, u1: float, z0: float, z1: float,
                flip: bool) -> int:
        """Photograph ``tex`` stretched once over the face ``[u0, u1] x [z0, z1]``; ``flip`` mirrors it
        horizontally (faces whose right-hand direction is -u)."""
        s = 0.998 * TEX_SIZE / (u1 - u0)  # the 0.998 and 0.25 keep nearest-texel lookups inside the photo
        t = 0.998 * TEX_SIZE / (z1 - z0)
        su, ou = (-s, u1 * s + 0.25) if flip else (s, -u0 * s + 0.25)
        return self.add(tex, su, -t, ou, z1 * t + 0.25, rng.uniform(0.9, 1.1, 3), np.zeros(3))


# --------------------------------------------------------------------------- roles


def _hsv(h: float, s: float, v: float) -> np.ndarray:
    """An RGB colour in 0..1 from hue (0..1), saturation and value."""
    rgb = cv2.cvtColor(np.array([[[h * 179, s * 255, v * 255]]], np.uint8), cv2.COLOR_HSV2RGB)
    return rgb[0, 0].astype(np.float64) / 255


def _wood(rng: np.random.Generator) -> np.ndarray:
    return _hsv(rng.uniform(0.05, 0.11), rng.uniform(0.35, 0.7), rng.uniform(0.35, 0.85))


def sample_material(materials: Materials, rng: np.random.Generator, role: str) -> int:
    """Draw a material for a surface ``role`` (see the table in this function)."""
    m, u = materials, rng.uniform
    if role == "wall":
        tint = _hsv(u(0, 1), u(0.0, 0.3), u(0.65, 0.95))
        return m.textured(rng, ("brick", "gravel", "moon", "cell", "grass"), (0.8, 3.0), tint, (0.1, 0.45),
                          banded=True)
    if role == "floor":
        tint = _wood(rng) if u() < 0.5 else _hsv(u(0, 1), u(0.0, 0.35), u(0.3, 0.8))
        return m.textured(rng, ("gravel", "grass", "checkerboard", "brick", "cell", "coins"), (0.5, 2.5), tint,
                          (0.35, 0.9))
    if role == "ceiling":
        return m.textured(rng, ("gravel", "moon", "cell"), (1.0, 3.0), _hsv(u(0, 1), u(0, 0.1), u(0.8, 1.0)),
                          (0.05, 0.25))
    if role == "skirting":
        return m.textured(rng, ("grass", "gravel"), (0.5, 1.5), _hsv(u(0, 1), u(0, 0.4), u(0.12, 0.3)), (0.2, 0.5))
    if role == "rail":
        tint = _wood(rng) if u() < 0.6 else _hsv(u(0, 1), u(0.2, 0.6), u(0.3, 0.7))
        return m.textured(rng, ("grass", "gravel", "brick"), (0.5, 1.5), tint, (0.2, 0.6))
    if role == "wood":
        return m.textured(rng, ("grass", "gravel", "brick", "moon"), (0.4, 1.5), _wood(rng), (0.3, 0.8))
    if role == "painted":
        return m.textured(rng, ("gravel", "moon", "cell"), (0.5, 2.0), _hsv(u(0, 1), u(0.05, 0.6), u(0.3, 0.95)),
                          (0.05, 0.3))
    if role == "fabric":
        return m.textured(rng, ("grass", "gravel", "checkerboard", "cell", "microaneurysms"), (0.2, 0.8),
                          _hsv(u(0, 1), u(0.3, 0.9), u(0.25, 0.8)), (0.3, 0.8))
    if role == "metal":
        return m.textured(rng, ("moon", "gravel", "cell"), (0.3, 1.0), _hsv(u(0, 1), u(0, 0.15), u(0.35, 0.8)),
                          (0.1, 0.4))
    if role == "plant":
        return m.textured(rng, ("grass", "gravel"), (0.2, 0.5), _hsv(u(0.22, 0.4), u(0.5, 0.9), u(0.25, 0.6)),
                          (0.6, 1.0))
    if role == "clutter":
        if u() < 0.6:
            return m.textured(rng, PHOTOS, (0.15, 0.6), _hsv(u(0, 1), u(0, 0.2), 1.0), (0.8, 1.0))
        return m.textured(rng, TEXTURES, (0.1, 0.5), _hsv(u(0, 1), u(0.3, 1.0), u(0.4, 1.0)), (0.4, 1.0))
    raise ValueError(f"unknown material role {role!r}")
