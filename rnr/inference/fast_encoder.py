"""A faster inference path for a trained :class:`~rnr.mapping.encoder.MapEncoder`: channels-last memory and
bfloat16 autocast of its convolutions.

F_reg and every localization step spend most of their time in the encoder's 3x3 convolutions (see
``rnr.bench.roofline``).  On CPUs with bfloat16 matrix units (Intel AMX, e.g. Sapphire Rapids, found in
``/proc/cpuinfo`` as ``amx_bf16``) and on recent GPUs, oneDNN / cuDNN run those convolutions several times
faster in bfloat16, and a channels-last layout saves the reorders around each one.  The latents come back
as float32 and are re-normalised per pixel, the weight logits as float32, so everything downstream (the
weighted projection, the localizer's correlation, the filter) runs as before.

This path changes the encoder's numbers (bfloat16 keeps 8 bits of mantissa: latent cosines to the float32
path of about 0.995 at worst, see ``tests/inference/test_fast_encoder.py`` and the bench's
``encoder_fast_*`` entries).  The stages that use trained encoders (build_maps, eval_localization,
replay_jackal, navigate) take it from the ``inference`` params through :func:`with_inference_precision`;
the default, float32 in the default layout, is the encoder itself, bit for bit, and the reported tables
come from it.  In a robot loop: ``CorrelationLocalizer(inference_encoder(model.encoder, "bfloat16"), ...)``.
"""

from __future__ import annotations

import warnings
from typing import TYPE_CHECKING

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from rnr.mapping.encoder import MapEncoder

if TYPE_CHECKING:
    from rnr.config import InferenceConfig
    from rnr.model import RNRMapModel

DTYPES = {"float32": torch.float32, "bfloat16": torch.bfloat16}
"""The inference precisions :func:`inference_encoder` accepts."""


class InferenceEncoder(nn.Module):
    """``MapEncoder``'s interface (``forward(rgb, depth_m, position)``, ``weight``, ``pe``, ``pe_bands``,
    ``latent_dim``, ``in_channels``) over a trained encoder run in ``dtype`` with ``channels_last`` memory."""

    def __init__(self, encoder: MapEncoder, dtype: str = "bfloat16", channels_last: bool = True):
        super().__init__()
        if dtype not in DTYPES:
            raise ValueError(f"inference dtype must be one of {sorted(DTYPES)}, got {dtype!r}")
        self.encoder = encoder.to(memory_format=torch.channels_last) if channels_last else encoder
        self.dtype, self.channels_last = dtype, channels_last
        self.weight, self.pe, self.pe_bands = encoder.weight, encoder.pe, encoder.pe_bands
        self.latent_dim, self.in_channels = encoder.latent_dim, encoder.in_channels
        self.logit_bound = encoder.logit_bound

    def forward(self, rgb: Tensor, depth_m: Tensor, position: Tensor | None = None) -> tuple[Tensor, Tensor | None]:
        """As :meth:`MapEncoder.forward`: latents [B, D, H, W] float32 (unit norm per pixel), logits [B, H, W]
        float32 or None."""
        if self.channels_last:
            rgb = rgb.contiguous(memory_format=torch.channels_last)
            depth_m = depth_m.contiguous(memory_format=torch.channels_last)
            position = None if position is None else position.contiguous(memory_format=torch.channels_last)
        low = self.dtype != "float32"
        with torch.autocast(device_type=rgb.device.type, dtype=DTYPES[self.dtype], enabled=low):
            latents, logits = self.encoder(rgb, depth_m, position)
        latents = F.normalize(latents.float(), dim=1).contiguous()
        return latents, None if logits is None else logits.float().contiguous()


def cpu_bfloat16_native() -> bool | None:
    """Whether oneDNN runs bfloat16 convolutions natively on this CPU (AVX-512 BF16 or AMX), None when
    this torch build cannot say.  Without it bfloat16 autocast is emulated: measured on a 2-core AMD EPYC
    with AVX2 only, the encoder took 0.5 s a frame in bfloat16 against 0.125 s in float32."""
    try:
        return bool(torch.ops.mkldnn._is_mkldnn_bf16_supported())
    except (AttributeError, RuntimeError):
        return None


def inference_encoder(encoder: MapEncoder, dtype: str = "float32", channels_last: bool = False) -> nn.Module:
    """``encoder`` itself for float32 without channels-last (bit for bit the training path), otherwise an
    :class:`InferenceEncoder` around it (which moves its weights to channels-last memory).  Warns when
    bfloat16 is asked for on a CPU that only emulates it (:func:`cpu_bfloat16_native`)."""
    if dtype == "float32" and not channels_last:
        return encoder
    on_cpu = next(encoder.parameters()).device.type == "cpu"
    if dtype == "bfloat16" and on_cpu and cpu_bfloat16_native() is False:
        warnings.warn(f"inference dtype bfloat16 on a CPU without native bfloat16 (torch reports "
                      f"{torch.backends.cpu.get_cpu_capability()}): it is emulated and runs several times slower "
                      "than float32 here; set inference.dtype: float32", RuntimeWarning, stacklevel=2)
    return InferenceEncoder(encoder, dtype, channels_last)


def with_inference_precision(model: RNRMapModel, cfg: InferenceConfig) -> RNRMapModel:
    """``model`` with its encoder replaced by ``inference_encoder(encoder, cfg.dtype, cfg.channels_last)``
    (in place; returned for chaining).  The default params (float32, channels-last) wrap the encoder;
    ``dtype: float32`` with ``channels_last: false`` leaves the model untouched."""
    model.encoder = inference_encoder(model.encoder, cfg.dtype, cfg.channels_last)
    return model
