"""One benchmark per pipeline component, each at the sizes the configuration gives.

Every function takes the whole :class:`~rnr.config.Config` (``load_params()`` for the defaults), an
optional ``device`` (default: ``resolve_device(cfg.device)``; scene rendering and resizing are
NumPy/OpenCV and always run on the CPU) and returns a :class:`ComponentResult`.  Timing follows
``cfg.bench`` (warm-up, repeats, ``max_seconds``).  Models are freshly initialised: see
:data:`rnr.bench.inputs.UNTRAINED_NOTE`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch

from rnr.bench.inputs import UNTRAINED_NOTE, BenchInputs, bench_inputs, build_map, empty_map, fresh_encoder, map_frames
from rnr.bench.timing import Timing, measure
from rnr.config import Config
from rnr.data.resize import FrameResampler
from rnr.data.scannet_layout import SceneIntrinsics
from rnr.device import resolve_device
from rnr.mapping import register_frames
from rnr.rendering import MapRenderer


@dataclass
class ComponentResult:
    """The timing of one component, the sizes it ran at and what the reader should know about it."""

    name: str
    timing: Timing
    device: str
    sizes: dict[str, Any] = field(default_factory=dict)
    note: str = ""

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, **self.timing.to_dict(), "device": self.device, "sizes": self.sizes,
                "note": self.note}


def _device(cfg: Config, device: torch.device | str | None) -> torch.device:
    """``device`` as given, a name (auto / cpu / cuda) resolved, or ``cfg.device`` resolved."""
    if isinstance(device, torch.device):
        return device
    return resolve_device(cfg.device if device is None else device)


def time_call(cfg: Config, fn: Callable[[], Any], memory: bool = True, warmup: int | None = None,
              min_repeats: int | None = None, setup: Callable[[], Any] | None = None) -> Timing:
    """``measure(fn)`` with ``cfg.bench``'s warm-up, repeats, time budget, minimum repeats and memory switch."""
    b = cfg.bench
    return measure(fn, b.warmup if warmup is None else warmup, b.repeats, memory=memory and b.memory,
                   max_seconds=b.max_seconds, min_repeats=b.min_repeats if min_repeats is None else min_repeats,
                   setup=setup)


# --------------------------------------------------------------------------- data


def synthetic_render(cfg: Config, device: torch.device | str | None = None) -> ComponentResult:
    """``Scene.render`` of one frame at the synthetic sensor's resolution (``synthetic.width`` x ``height``)."""
    inputs = bench_inputs(cfg)
    w, h = inputs.full_size
    T = inputs.poses[0]
    timing = time_call(cfg, lambda: inputs.scene.render(T, inputs.K_full, w, h))
    return ComponentResult("synthetic_render", timing, "cpu", {"width": w, "height": h},
                           "NumPy ray casting of the procedural scene (CPU)")


def resize_frame(cfg: Config, device: torch.device | str | None = None) -> ComponentResult:
    """``rnr.data.resize.FrameResampler`` on one synthetic sensor frame: depth (nearest), colour (area + bilinear)."""
    inputs = bench_inputs(cfg)
    w, h = inputs.full_size
    rgb, depth = inputs.scene.render(inputs.poses[0], inputs.K_full, w, h)
    raw = np.rint(depth * 1000.0).astype(np.uint16)
    resampler = FrameResampler(SceneIntrinsics(inputs.K_full, inputs.K_full, (w, h), (w, h), np.eye(4), np.eye(4)),
                               cfg.resize)

    def run() -> None:
        resampler.color(rgb, resampler.depth(raw))

    timing = time_call(cfg, run)
    return ComponentResult("resize_frame", timing, "cpu",
                           {"from": [w, h], "to": list(resampler.cam.size), "focal": cfg.resize.focal},
                           "OpenCV remap (CPU)")


# --------------------------------------------------------------------------- mapping and rendering


def f_reg(cfg: Config, device: torch.device | str | None = None) -> ComponentResult:
    """F_reg of one resized frame (encoder + back-projection + weighted scatter) fused into a global map."""
    dev = _device(cfg, device)
    inputs = bench_inputs(cfg)
    encoder = fresh_encoder(cfg, dev)
    gmap = empty_map(inputs, dev)
    rgb, depth, pose, K = inputs.tensors([0], dev)

    @torch.no_grad()
    def run() -> None:
        local = register_frames(encoder, rgb, depth, K, pose, inputs.grid, cfg.model.map)
        gmap.add(local.S, local.N)

    timing = time_call(cfg, run)
    w, h = inputs.size
    return ComponentResult("f_reg", timing, str(dev), _map_sizes(cfg, inputs) | {"width": w, "height": h},
                           f"per frame, as build_maps times it; encoder {UNTRAINED_NOTE}")


def render_image(cfg: Config, device: torch.device | str | None = None) -> ComponentResult:
    """``MapRenderer.render_image`` of every pixel of one resized frame from a map of the map frames."""
    dev = _device(cfg, device)
    inputs = bench_inputs(cfg)
    gmap = build_map(fresh_encoder(cfg, dev), inputs, map_frames(inputs), dev)
    torch.manual_seed(cfg.data_seed)
    renderer = MapRenderer(cfg.model.renderer, cfg.model.encoder.latent_dim).to(dev).eval()
    latents = gmap.latents()
    K = torch.from_numpy(inputs.K.astype(np.float32)).to(dev)
    T = torch.from_numpy(inputs.poses[1].astype(np.float32)).to(dev)
    w, h = inputs.size
    origin, cell = gmap.grid.origin_xy, gmap.grid.cell_size
    timing = time_call(cfg, lambda: renderer.render_image(latents, origin, cell, K, T, h, w))
    r = cfg.model.renderer
    return ComponentResult("render_image", timing, str(dev),
                           {"width": w, "height": h, "rays": w * h, "samples": r.samples, "mlp": [r.layers, r.width]},
                           f"renderer and encoder {UNTRAINED_NOTE}")


def mapping(cfg: Config, n_frames: int, device: torch.device | str | None = None) -> ComponentResult:
    """A global map from ``n_frames`` resized frames registered one at a time (F_reg + fusion each)."""
    dev = _device(cfg, device)
    inputs = bench_inputs(cfg, max(n_frames, 10, *cfg.bench.frames))
    encoder = fresh_encoder(cfg, dev)
    idx = np.arange(n_frames)
    # no warm-up: the per-frame F_reg is warm after a frame; slow whole-map runs are timed at least once;
    # no memory run (a map's peak is F_reg's plus the fixed-size sums)
    timing = time_call(cfg, lambda: build_map(encoder, inputs, idx, dev), warmup=0, min_repeats=1, memory=False)
    return ComponentResult(f"mapping_{n_frames}", timing, str(dev), _map_sizes(cfg, inputs) | {"frames": n_frames},
                           f"whole map, frames one at a time (host-to-device copies included); {UNTRAINED_NOTE}")


def _map_sizes(cfg: Config, inputs: BenchInputs) -> dict[str, Any]:
    return {"map_size": inputs.grid.size, "latent_dim": cfg.model.encoder.latent_dim,
            "encoder_width": cfg.model.encoder.width, "weight": cfg.weight, "pe": cfg.pe}
