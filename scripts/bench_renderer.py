"""Time the map renderer on this machine's CPU (or GPU with ``--device cuda``).

Prints the median ms to render one 102 x 137 image (fx = fy = 128, no grad) and the median ms of a
forward + backward pass over 1024 training rays (stratified, gradients into the field and the map),
for the default ``RendererConfig`` and for the paper size (8 x 128, 64 samples, 10 bands).

    .venv/bin/python scripts/bench_renderer.py [--repeats 5] [--device cpu] [--threads N]
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time

import torch

from rnr.config import EncoderConfig, MapConfig, RendererConfig
from rnr.rendering import MapRenderer, camera_rays

H, W, FOCAL = 102, 137, 128.0
PAPER = RendererConfig(layers=8, width=128, pe_bands=10, samples=64)


def _median_ms(fn, repeats: int, device: torch.device) -> float:
    fn()  # warm-up
    times = []
    for _ in range(repeats):
        if device.type == "cuda":
            torch.cuda.synchronize()
        start = time.perf_counter()
        fn()
        if device.type == "cuda":
            torch.cuda.synchronize()
        times.append((time.perf_counter() - start) * 1e3)
    return statistics.median(times)


def bench(cfg: RendererConfig, repeats: int, device: torch.device) -> tuple[float, float]:
    """(ms per image, ms per 1024 training rays) for ``cfg`` on a random 128 x 128 map."""
    gen = torch.Generator().manual_seed(0)
    mcfg, dim = MapConfig(), EncoderConfig().latent_dim
    renderer = MapRenderer(cfg, dim).to(device)
    latents = torch.randn(dim, mcfg.size, mcfg.size, generator=gen).to(device).requires_grad_()
    half = mcfg.size * mcfg.cell_size / 2
    origin = (-half, -half)
    T_wc = torch.eye(4, device=device)
    T_wc[:3, :3] = torch.tensor([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])  # looking along +x
    T_wc[2, 3] = 1.2
    K = torch.tensor([[FOCAL, 0.0, (W - 1) / 2], [0.0, FOCAL, (H - 1) / 2], [0.0, 0.0, 1.0]], device=device)
    pixels = torch.randint(0, H * W, (1024,), generator=gen).to(device)
    origins, dirs, z_scale = camera_rays(K, T_wc, H, W, pixels)

    def image() -> None:
        renderer.render_image(latents.detach(), origin, mcfg.cell_size, K, T_wc, H, W)

    def train_step() -> None:
        out = renderer.render_rays(latents, origin, mcfg.cell_size, origins, dirs, z_scale, stratified=True)
        loss = out["rgb"].abs().mean() + out["depth"].abs().mean() / 10
        renderer.zero_grad(set_to_none=True)
        latents.grad = None
        loss.backward()

    return _median_ms(image, repeats, device), _median_ms(train_step, repeats, device)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--threads", type=int, default=0, help="intra-op CPU threads (0: torch's default)")
    args = parser.parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)
    device = torch.device(args.device)
    print(f"device {device}, torch {torch.__version__}, {torch.get_num_threads()} threads, image {H} x {W}")
    for name, cfg in (("default", RendererConfig()), ("paper", PAPER)):
        img_ms, train_ms = bench(cfg, args.repeats, device)
        size = {k: v for k, v in dataclasses.asdict(cfg).items() if k in ("layers", "width", "pe_bands", "samples")}
        points = H * W * cfg.samples
        print(f"{name:8s} {size}: image {img_ms:9.1f} ms ({points / img_ms / 1e3:.2f} M points/s), "
              f"1024 train rays fwd+bwd {train_ms:8.1f} ms")


if __name__ == "__main__":
    main()
