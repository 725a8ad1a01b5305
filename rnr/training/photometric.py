"""Photometric augmentation of the autoencoder's training clips (sim-to-real; ``train_autoencoder.photometric``).

A departure from the paper, which trains on ScanNet's own frames: the embedded synthetic scenes have one camera
response and no sensor artefacts, while real cameras differ in exposure, white balance and tone curve, and their
images are blurred, noisy and JPEG-compressed.  Each clip draws one :class:`CameraResponse` from its random stream:

* colour (every clip frame alike, the encoder's input and the rendering targets both): ``x -> clip(x g_c)^gamma``
  with ``g_c = 2^(exposure + white balance_c)`` per channel: the same scene as another camera saw it, so the map
  holds that camera's colours and the renderer reproduces them;
* degradations (the encoder's input only): Gaussian blur, Gaussian noise, JPEG re-encoding: the encoder learns
  to see through them, the targets stay the clean (colour-changed) frames.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from rnr.config import PhotometricConfig


@dataclass(frozen=True)
class CameraResponse:
    """One clip's camera: ``gain`` [3] per-channel multiplier, ``gamma`` exponent, and the input's degradations
    (``blur_sigma`` pixels, ``noise_std`` in [0, 1] colour units, ``jpeg_quality``, 0 = none)."""

    gain: tuple[float, float, float]
    gamma: float
    blur_sigma: float = 0.0
    noise_std: float = 0.0
    jpeg_quality: int = 0


def draw_response(cfg: PhotometricConfig, rng: np.random.Generator) -> CameraResponse:
    """A :class:`CameraResponse` drawn from ``cfg``'s ranges (a range of 0 draws nothing from ``rng``)."""

    def sym(a: float) -> float:
        return float(rng.uniform(-a, a)) if a > 0 else 0.0

    exposure = sym(cfg.exposure_stops)
    balance = [sym(cfg.white_balance) for _ in range(3)]
    gain = tuple(float(2.0 ** (exposure + b)) for b in balance)
    gamma = float(2.0 ** sym(cfg.gamma))
    blur = float(rng.uniform(0.0, cfg.blur_sigma_px)) if cfg.blur_sigma_px > 0 else 0.0
    noise = float(rng.uniform(0.0, cfg.noise_std)) if cfg.noise_std > 0 else 0.0
    quality = int(rng.integers(cfg.jpeg_quality_min, 96)) if cfg.jpeg_quality_min > 0 else 0
    return CameraResponse(gain, gamma, blur, noise, quality)


def apply_colour(rgb: np.ndarray, response: CameraResponse) -> np.ndarray:
    """``rgb`` [..., 3] float in [0, 1] through the response's colour: ``clip(rgb g_c, 0, 1)^gamma`` (float32)."""
    gained = np.clip(np.asarray(rgb, np.float32) * np.asarray(response.gain, np.float32), 0.0, 1.0)
    return (gained ** np.float32(response.gamma)).astype(np.float32)


def camera_input(rgb: np.ndarray, response: CameraResponse, rng: np.random.Generator) -> np.ndarray:
    """The encoder's view of frames ``rgb`` [B, H, W, 3] uint8: the response's colour, then blur, noise (drawn
    from ``rng``) and JPEG, as uint8 [B, H, W, 3]."""
    out = []
    for frame in np.asarray(rgb):
        x = apply_colour(frame.astype(np.float32) / 255.0, response)
        if response.blur_sigma > 0:
            x = cv2.GaussianBlur(x, (0, 0), response.blur_sigma, borderType=cv2.BORDER_REFLECT)
        if response.noise_std > 0:
            x = x + rng.normal(0.0, response.noise_std, x.shape).astype(np.float32)
        x8 = (np.clip(x, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)
        if response.jpeg_quality:
            ok, buf = cv2.imencode(".jpg", np.ascontiguousarray(x8[..., ::-1]),
                                   [cv2.IMWRITE_JPEG_QUALITY, response.jpeg_quality])
            if not ok:
                raise RuntimeError("photometric augmentation: OpenCV could not encode a JPEG")
            x8 = cv2.imdecode(buf, cv2.IMREAD_COLOR)[..., ::-1]
        out.append(np.ascontiguousarray(x8))
    return np.stack(out)
