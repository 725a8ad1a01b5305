"""Benchmark the synthetic scene generator: median ms/frame and frames/s of rendering
(with and without depth noise) and of rendering + writing the ScanNet export files.

    .venv/bin/python scripts/bench_synthetic.py [--frames 30] [--seed 0] [--width 640 --height 480]
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
import time
from pathlib import Path

import numpy as np

from rnr.config import SyntheticConfig
from rnr.data.scannet_layout import ExportWriter, SceneIntrinsics
from rnr.data.synthetic import apply_depth_noise, intrinsics_matrix, make_scene, make_trajectory


def _report(name: str, seconds: list[float]) -> None:
    ms = 1000 * float(np.median(seconds))
    print(f"{name:28s} median {ms:7.1f} ms/frame  {1000 / ms:6.1f} frames/s")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--frames", type=int, default=30)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--width", type=int, default=640)
    parser.add_argument("--height", type=int, default=480)
    parser.add_argument("--rooms", type=int, default=3, help="rooms per scene")
    args = parser.parse_args()
    base = SyntheticConfig()
    scale = args.width / base.width
    cfg = dataclasses.replace(base, width=args.width, height=args.height, fx=base.fx * scale, fy=base.fy * scale,
                              cx=base.cx * scale, cy=base.cy * args.height / base.height,
                              frames_per_scene=args.frames, min_rooms=args.rooms, max_rooms=args.rooms)
    t0 = time.perf_counter()
    scene = make_scene(cfg, args.seed)
    t1 = time.perf_counter()
    poses = make_trajectory(scene, cfg, np.random.default_rng(args.seed))
    t2 = time.perf_counter()
    K = intrinsics_matrix(cfg)
    print(f"scene: {len(scene.layout.rooms)} rooms, {len(scene.layout.obstacles)} obstacles, "
          f"made in {t1 - t0:.2f} s; trajectory of {len(poses)} frames in {t2 - t1:.2f} s; "
          f"{cfg.width}x{cfg.height}")
    scene.render(poses[0], K, cfg.width, cfg.height)  # warm-up (ray cache, compiled scene)
    rng = np.random.default_rng(0)
    render, noisy, written = [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        writer = ExportWriter(Path(tmp) / "scene", SceneIntrinsics(K, K, (cfg.width, cfg.height),
                                                                   (cfg.width, cfg.height), np.eye(4), np.eye(4)))
        for i, T in enumerate(poses):
            a = time.perf_counter()
            rgb, depth = scene.render(T, K, cfg.width, cfg.height)
            b = time.perf_counter()
            raw = np.rint(apply_depth_noise(depth, cfg, rng) * 1000).astype(np.uint16)
            c = time.perf_counter()
            writer.write_frame(i, rgb, raw, T)
            d = time.perf_counter()
            render.append(b - a)
            noisy.append(c - a)
            written.append(d - a)
    _report("render", render)
    _report("render + depth noise", noisy)
    _report("render + noise + write", written)


if __name__ == "__main__":
    main()
