"""Median milliseconds per frame of F_reg (encoder + register) at the resized 102 x 137 size on this machine.

    .venv/bin/python scripts/bench_registration.py [--repeats 20]

Prints, for each Weight x PE variant at the default sizes: back-projection, registration mask and
positional encoding; the encoder network; register (beta and the scatter); and all of F_reg.
Then the vectorised register against the reference loop on a small image.  Uses torch's default thread count.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable

import torch

from rnr.config import EncoderConfig, MapConfig
from rnr.mapping import (
    MapEncoder,
    backproject_frames,
    grid_for_scene,
    pixel_position_encoding,
    pixel_weights,
    register,
    register_reference,
    registration_mask,
)


def timing_ms(fn: Callable[[], object], repeats: int) -> tuple[float, float]:
    """(median, min) milliseconds of ``fn()`` over ``repeats`` runs after one warm-up run."""
    fn()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return 1000 * statistics.median(times), 1000 * min(times)


def frame(h: int, w: int) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """A camera 1.3 m above the floor looking along +x at a random scene: (rgb, depth, K, T_wc)."""
    gen = torch.Generator().manual_seed(0)
    depth = 0.5 + 5.0 * torch.rand(1, h, w, generator=gen)
    depth[torch.rand(1, h, w, generator=gen) < 0.05] = 0.0
    K = torch.tensor([[128.0, 0.0, (w - 1) / 2], [0.0, 128.0, (h - 1) / 2], [0.0, 0.0, 1.0]])
    T = torch.eye(4)[None].clone()
    T[0, :3, :3] = torch.tensor([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
    T[0, 2, 3] = 1.3
    return torch.rand(1, 3, h, w, generator=gen), depth, K, T


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=20)
    args = parser.parse_args()
    map_cfg, enc_cfg = MapConfig(), EncoderConfig()
    rgb, depth, K, T = frame(102, 137)
    grid = grid_for_scene(T, map_cfg)
    print(f"torch {torch.__version__}, {torch.get_num_threads()} threads; image 102 x 137, map "
          f"{map_cfg.size}^2 x D={enc_cfg.latent_dim}, encoder width {enc_cfg.width}; median of {args.repeats}")
    print("milliseconds per frame, median (min): the min shows the cost without other load on the CPU")
    print(f"{'variant':<18}{'geometry+PE':>16}{'encoder':>16}{'register':>16}{'F_reg':>16}")
    for weight, pe in ((False, False), (True, False), (False, True), (True, True)):
        encoder = MapEncoder(enc_cfg, weight=weight, pe=pe).eval()

        def geometry(pe=pe):
            points = backproject_frames(depth, K, T)
            mask = registration_mask(points, depth, grid, map_cfg)
            position = pixel_position_encoding(points, grid.origin_xy, grid.cell_size, enc_cfg.pe_bands, mask) \
                if pe else None
            return points, mask, position

        def f_reg(encoder=encoder, geometry=geometry):
            points, mask, position = geometry()
            latents, logits = encoder(rgb, depth.unsqueeze(1), position)
            return register(latents, pixel_weights(logits, mask), points, depth, grid, map_cfg)

        with torch.no_grad():
            points, mask, position = geometry()
            latents, logits = encoder(rgb, depth.unsqueeze(1), position)
            times = [timing_ms(fn, args.repeats) for fn in (
                geometry,
                lambda encoder=encoder, position=position: encoder(rgb, depth.unsqueeze(1), position),
                lambda p=points, m=mask, c=latents, b=logits: register(c, pixel_weights(b, m), p, depth, grid, map_cfg),
                f_reg)]
        name = f"weight={'on' if weight else 'off'} pe={'on' if pe else 'off'}"
        print(f"{name:<18}" + "".join(f"{f'{med:.1f} ({low:.1f})':>16}" for med, low in times))

    h, w = 48, 64
    _, small_depth, small_K, _ = frame(h, w)
    points = backproject_frames(small_depth, small_K, T)
    latents = torch.nn.functional.normalize(torch.randn(1, enc_cfg.latent_dim, h, w), dim=1)
    beta = pixel_weights(torch.randn(1, h, w), registration_mask(points, small_depth, grid, map_cfg))
    args_small = (latents, beta, points, small_depth, grid, map_cfg)
    t_fast, _ = timing_ms(lambda: register(*args_small), args.repeats)
    t_ref, _ = timing_ms(lambda: register_reference(*args_small), 3)
    print(f"register at {h} x {w} (median): vectorised {t_fast:.2f} ms, reference loop {t_ref:.0f} ms "
          f"({t_ref / t_fast:.0f}x faster)")


if __name__ == "__main__":
    main()
