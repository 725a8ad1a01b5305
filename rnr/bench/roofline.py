"""How close the map encoder runs to what this machine can do, and what a narrower encoder would cost.

F_reg's time is mostly the encoder's convolutions (``loc_encoder`` in the bench).  To tell a slow
implementation from a big network, this module counts the encoder's multiply-adds on a real pass
(:func:`conv_macs`: forward hooks on every ``Conv2d``, equal to the closed form
:func:`encoder_macs_reference`), times it, and divides: the rate it reaches in GFLOP/s (2 FLOPs per
multiply-add).  Beside it, the rate of a large float32 matrix product on the same threads
(:func:`matmul_rate`) is the machine's practical peak.  An encoder near that peak can only get faster by
doing less work: :func:`encoder_widths` times freshly initialised encoders of other widths on the same frame
(``bench.encoder_widths``), so the cost of a narrower encoder can be read off before training one.
:func:`fast_paths` times the other way out, the same encoder in bfloat16 with channels-last memory
(``rnr.inference.fast_encoder``), for F_reg and a whole localization step, with the latents' agreement.
"""

from __future__ import annotations

import copy
import dataclasses
import warnings
from typing import Any

import torch
from torch import nn

from rnr.bench.components import ComponentResult, _device, time_call
from rnr.bench.inputs import UNTRAINED_NOTE, bench_inputs
from rnr.bench.tracking import localization_step
from rnr.config import Config
from rnr.inference.fast_encoder import inference_encoder
from rnr.mapping import MapEncoder, backproject_frames, pixel_position_encoding, register_frames, registration_mask


def conv_macs(module: nn.Module, *inputs: Any) -> int:
    """Multiply-adds of every ``nn.Conv2d`` in ``module`` over one forward pass on ``inputs`` (bias adds and
    pointwise ops not counted): per conv, output elements x (input channels / groups) x kernel area."""
    total = 0

    def hook(conv: nn.Conv2d, _args: Any, out: torch.Tensor) -> None:
        nonlocal total
        kh, kw = conv.kernel_size
        total += out.numel() * (conv.in_channels // conv.groups) * kh * kw

    handles = [m.register_forward_hook(hook) for m in module.modules() if isinstance(m, nn.Conv2d)]
    try:
        with torch.no_grad():
            module(*inputs)
    finally:
        for h in handles:
            h.remove()
    return int(total)


def encoder_macs_reference(in_channels: int, width: int, latent_dim: int, weight: bool, height: int,
                           frame_width: int) -> int:
    """The closed form of :func:`conv_macs` for one frame through ``MapEncoder``: stem, full-resolution
    block, stride-2 block with its 1x1 skip, half-resolution block, 1x1 heads."""
    full = height * frame_width
    half = ((height + 1) // 2) * ((frame_width + 1) // 2)
    k3 = 9 * width * width
    macs = full * 9 * in_channels * width          # stem
    macs += full * 2 * k3                          # full-resolution residual block
    macs += half * (2 * k3 + width * width)        # stride-2 block: two 3x3 and the 1x1 skip
    macs += half * 2 * k3                          # half-resolution block
    macs += full * width * (latent_dim + (1 if weight else 0))  # heads
    return int(macs)


def matmul_rate(cfg: Config, device: torch.device | str | None = None, n: int = 1024) -> ComponentResult:
    """One float32 ``n x n`` matrix product (2 n^3 FLOPs): the practical peak of these threads."""
    dev = _device(cfg, device)
    g = torch.Generator().manual_seed(cfg.data_seed)
    a = torch.randn(n, n, generator=g).to(dev)
    b = torch.randn(n, n, generator=g).to(dev)
    timing = time_call(cfg, lambda: a @ b, memory=False)
    gflop = 2.0 * n ** 3 / 1e9
    return ComponentResult(f"matmul_{n}", timing, str(dev),
                           {"n": n, "gflop": gflop, "gflops": gflop / (timing.median_ms / 1e3)},
                           "float32 matrix product: the practical FLOP rate of these threads")


def _frame_inputs(cfg: Config, encoder: MapEncoder, dev: torch.device) -> tuple:
    """(rgb [1, 3, H, W], depth [1, 1, H, W], position or None) of the bench's first frame for ``encoder``."""
    inputs = bench_inputs(cfg)
    rgb, depth, pose, K = inputs.tensors([0], dev)
    position = None
    if encoder.pe:
        points = backproject_frames(depth, K, pose)
        mask = registration_mask(points, depth, inputs.grid, cfg.model.map)
        position = pixel_position_encoding(points, inputs.grid.origin_xy, inputs.grid.cell_size, encoder.pe_bands,
                                           mask)
    return rgb, depth.unsqueeze(1), position


def encoder_widths(cfg: Config, device: torch.device | str | None = None,
                   widths: list[int] | None = None) -> list[ComponentResult]:
    """The encoder alone on one resized frame (positional encoding precomputed) at each width (default
    ``bench.encoder_widths``; the configured width is the model the stages train), with its GFLOP and rate."""
    dev = _device(cfg, device)
    out = []
    for width in widths if widths is not None else cfg.bench.encoder_widths:
        enc_cfg = dataclasses.replace(cfg.model.encoder, width=int(width))
        torch.manual_seed(cfg.data_seed)
        encoder = MapEncoder(enc_cfg, weight=cfg.weight, pe=cfg.pe).to(dev).eval()
        args = _frame_inputs(cfg, encoder, dev)
        gflop = 2.0 * conv_macs(encoder, *args) / 1e9
        with torch.no_grad():
            timing = time_call(cfg, lambda enc=encoder, a=args: enc(*a), memory=False)
        _, _, h, w = args[0].shape
        out.append(ComponentResult(
            f"encoder_w{width}", timing, str(dev),
            {"width": int(width), "height": h, "frame_width": w, "in_channels": encoder.in_channels,
             "gflop": gflop, "gflops": gflop / (timing.median_ms / 1e3),
             "configured": int(width) == cfg.model.encoder.width},
            f"encoder alone, one frame (positional encoding precomputed); {UNTRAINED_NOTE}"))
    return out


def fast_paths(cfg: Config, case: Any, dtype: str = "bfloat16") -> list[ComponentResult]:
    """F_reg, the encoder alone and the localization step with the filter through
    ``rnr.inference.fast_encoder.InferenceEncoder`` (``dtype``, channels-last) on the CPU case of the suite, and
    the latents' cosine to the float32 encoder's on that frame (min and median over the valid pixels)."""
    dev = case.device
    with warnings.catch_warnings():  # timing the emulated path is the point here; the table says it is emulated
        warnings.filterwarnings("ignore", message="inference dtype bfloat16 on a CPU without native bfloat16")
        fast = inference_encoder(copy.deepcopy(case.encoder), dtype, channels_last=True).eval()
    inputs = case.inputs
    rgb, depth, pose, K = inputs.tensors([0], dev)
    args = _frame_inputs(cfg, case.encoder, dev)
    with torch.no_grad():
        ref, _ = case.encoder(*args)
        lat, _ = fast(*args)
    valid = (args[1][:, 0] > 0).flatten()
    cos = (ref * lat).sum(1).flatten()[valid]
    agreement = {"latent_cos_min": round(float(cos.min()), 5), "latent_cos_median": round(float(cos.median()), 6)}
    out = []
    with torch.no_grad():
        timing = time_call(cfg, lambda: fast(*args), memory=False)
    out.append(ComponentResult(f"encoder_fast_{dtype}", timing, str(dev),
                               {"dtype": dtype, "channels_last": True, **agreement},
                               f"the encoder alone through InferenceEncoder; {UNTRAINED_NOTE}"))
    gmap = copy.deepcopy(case.gmap)

    @torch.no_grad()
    def run() -> None:
        local = register_frames(fast, rgb, depth, K, pose, inputs.grid, cfg.model.map)
        gmap.add(local.S, local.N)

    out.append(ComponentResult(f"f_reg_fast_{dtype}", time_call(cfg, run, memory=False), str(dev),
                               {"dtype": dtype, "channels_last": True},
                               f"F_reg per frame through InferenceEncoder; {UNTRAINED_NOTE}"))
    out.append(localization_step(cfg, case, particle_filter=True, encoder=fast, suffix=f"_fast_{dtype}"))
    return out


def fast_summary(fast: list[ComponentResult], results: dict[str, ComponentResult]) -> dict[str, Any]:
    """The :func:`fast_paths` medians (ms) by name, the latents' agreement, and the speed-ups of F_reg and the
    localization step over their float32 runs in ``results`` (by component name)."""
    summary: dict[str, Any] = {r.name: round(r.timing.median_ms, 3) for r in fast}
    summary |= {k: v for k, v in fast[0].sizes.items() if k.startswith("latent_cos")}
    dtype = fast[0].sizes["dtype"]
    for key, name in (("f_reg_ms", "f_reg"), ("localization_pf_ms", "localization_pf_step")):
        slow, quick = results.get(name), results.get(f"{name}_fast_{dtype}")
        if slow is not None and quick is not None:
            summary[f"{key}_speedup"] = round(slow.timing.median_ms / quick.timing.median_ms, 2)
    return summary


def roofline_summary(widths: list[ComponentResult], matmul: ComponentResult, configured_width: int) -> dict[str, Any]:
    """The configured encoder's GFLOP per frame, its rate, the matmul rate and their ratio; ms per width."""
    rate = matmul.sizes["gflops"]
    mine = next((r for r in widths if r.sizes["width"] == configured_width), None)
    summary: dict[str, Any] = {"matmul_gflops": round(rate, 1),
                               "widths": {str(r.sizes["width"]): {"ms": round(r.timing.median_ms, 3),
                                                                  "gflop": round(r.sizes["gflop"], 3),
                                                                  "gflops": round(r.sizes["gflops"], 1)}
                                          for r in widths}}
    if mine is not None:
        summary.update(encoder_width=configured_width, encoder_gflop=round(mine.sizes["gflop"], 3),
                       encoder_ms=round(mine.timing.median_ms, 3), encoder_gflops=round(mine.sizes["gflops"], 1),
                       encoder_fraction_of_matmul=round(mine.sizes["gflops"] / rate, 3))
    return summary

