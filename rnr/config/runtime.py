"""How stages run and the benchmarks."""

from __future__ import annotations

from dataclasses import dataclass

from rnr.config.fields import param


@dataclass
class RuntimeConfig:
    """How stages run, not what they compute: no stage lists this section as a DVC param, since changing it
    changes memory and speed, never a result."""

    scene_cache: int = param(0, "training stages: resized scenes each process keeps in memory, reading the others when a step draws them (0 = the whole split read up front; for ScanNet under torchrun, e.g. 16)", ge=0)


@dataclass
class BenchConfig:
    """Benchmark stage: repeats and scaling sweeps."""

    warmup: int = param(3, "untimed runs before timing", ge=0)
    repeats: int = param(20, "timed runs per measurement (medians are reported)", ge=1)
    map_sizes: list[int] = param([64, 128, 256, 512], "map sides (cells) of the localization scaling curve")
    rotations: list[int] = param([18, 36, 72], "rotation counts of the localization scaling curve")
    particles: list[int] = param([100, 1000, 10000], "particle counts of the filter scaling curve")
    frames: list[int] = param([10, 50, 200], "frame counts of the mapping scaling curve")
    encoder_widths: list[int] = param([32, 48, 64], "encoder widths timed on one frame beside the configured one (GFLOP, GFLOP/s against a float32 matmul: rnr.bench.roofline)")
    max_seconds: float = param(4.0, "time budget of one measurement: slow calls get fewer repeats (at least min_repeats) and warm-ups (at least 1)", gt=0)
    min_repeats: int = param(3, "timed runs of a measurement even when they overrun max_seconds", ge=1)
    memory: bool = param(True, "measure each component's peak memory on one more, untimed call")
    threads: int = param(0, "torch threads while timing (0 = torch's default, one per core); recorded in bench.json", ge=0)
    gsn_renderer: bool = param(True, "also time Loc-NeRF and the optimisation baseline with the renderer at GSN's sizes (configs/paper.yaml: 8 layers x 128, 10 bands, 64 samples), and their ratios to ours (bench.*_gsn_*); skipped when model.renderer has them")
