"""The whole benchmark: every component, the three localizers on one frame, the scaling curves, and the
machine they ran on, as one JSON-ready report (``reports/bench.json``)."""

from __future__ import annotations

import dataclasses
import platform
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import torch

from rnr.bench import components as comp
from rnr.bench.components import ComponentResult
from rnr.bench.inputs import UNTRAINED_NOTE
from rnr.bench.localization import localization_case, localization_parts, particle_filter_update
from rnr.bench.roofline import encoder_widths, fast_paths, fast_summary, matmul_rate, roofline_summary
from rnr.bench.scaling import scaling_curves
from rnr.bench.timing import process_max_rss_mb
from rnr.bench.tracking import (
    CPU,
    goal_check,
    gsn_renderer_config,
    loc_nerf_step,
    localization_step,
    navigation_decision,
    optim_step,
)
from rnr.config import Config
from rnr.device import describe_device
from rnr.inference.fast_encoder import cpu_bfloat16_native

HEADLINE = {"f_reg_ms": "f_reg", "localization_pf_ms": "localization_pf_step", "loc_nerf_ms": "loc_nerf_step",
            "optim_ms": "optim_step"}
"""bench.json's headline keys and the component each is the median of."""

GSN_HEADLINE = {"loc_nerf_gsn_ms": "loc_nerf_step_gsn", "optim_gsn_ms": "optim_step_gsn"}
"""Headline keys of the baselines with the renderer at GSN's sizes (``bench.gsn_renderer``), when measured."""

RATIOS = (("loc_nerf_ratio", "loc_nerf_ms"), ("optim_ratio", "optim_ms"),
          ("loc_nerf_gsn_ratio", "loc_nerf_gsn_ms"), ("optim_gsn_ratio", "optim_gsn_ms"))
"""Each ratio key and the baseline time it divides by ours (``localization_pf_ms``)."""

def quick_config(cfg: Config) -> Config:
    """``--quick``: one warm-up, three repeats within 1 s (slow calls timed once), no memory runs, two points
    per curve."""
    b = cfg.bench
    quick = dataclasses.replace(b, warmup=1, repeats=3, max_seconds=1.0, min_repeats=1, memory=False,
                                map_sizes=b.map_sizes[:2], rotations=b.rotations[:2], particles=b.particles[:2],
                                frames=b.frames[:2], encoder_widths=b.encoder_widths[:1])
    return dataclasses.replace(cfg, bench=quick)


def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo``), else ``platform.processor()``."""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def environment(device: torch.device) -> dict[str, Any]:
    """Where the numbers come from: CPU (its vector capability and whether it runs bfloat16 natively),
    thread count, device, library versions."""
    return {"cpu_model": cpu_model(), "cpu_capability": torch.backends.cpu.get_cpu_capability(),
            "cpu_bfloat16_native": cpu_bfloat16_native(), "threads": torch.get_num_threads(),
            "device": describe_device(device), "torch": torch.__version__, "numpy": np.__version__,
            "python": platform.python_version()}


def run_bench(cfg: Config, device: torch.device | str | None = None,
              log: Callable[[str], None] = lambda msg: None) -> dict[str, Any]:
    """Run every benchmark at ``cfg``'s sizes on ``device`` (a name for ``resolve_device``, default ``cfg.device``);
    ``log`` gets one line per measurement as it finishes."""
    t0 = time.perf_counter()
    dev = comp._device(cfg, device)
    results: dict[str, ComponentResult] = {}

    def add(items: ComponentResult | list[ComponentResult]) -> None:
        for r in items if isinstance(items, list) else [items]:
            results[r.name] = r
            log(f"{r.name:<26} {r.timing.median_ms:12.3f} ms  (n={r.timing.n}, {r.device})")

    for fn in (comp.synthetic_render, comp.resize_frame, comp.f_reg, comp.render_image):
        add(fn(cfg, dev))
    case = localization_case(cfg, dev)
    add(localization_parts(cfg, dev, case))
    add(particle_filter_update(cfg, None, dev, case))
    cpu_case = case if dev.type == "cpu" else localization_case(cfg, CPU)
    add(localization_step(cfg, cpu_case, particle_filter=True))
    add(localization_step(cfg, cpu_case, particle_filter=False))
    add(loc_nerf_step(cfg, cpu_case))
    add(optim_step(cfg, cpu_case))
    gsn = gsn_renderer_config(cfg) if cfg.bench.gsn_renderer else None
    if gsn is not None:
        add(loc_nerf_step(gsn, cpu_case, suffix="_gsn"))
        add(optim_step(gsn, cpu_case, suffix="_gsn"))
    add(navigation_decision(cfg, cpu_case))
    add(goal_check(cfg, cpu_case))
    widths = sorted({*cfg.bench.encoder_widths, cfg.model.encoder.width})
    width_results = encoder_widths(cfg, dev, widths)
    add(width_results)
    matmul = matmul_rate(cfg, dev)
    add(matmul)
    fast = fast_paths(cfg, cpu_case)
    add(fast)
    fast_float32 = fast_paths(cfg, cpu_case, "float32")
    add(fast_float32)
    roofline = roofline_summary(width_results, matmul, cfg.model.encoder.width)
    roofline["bfloat16"] = fast_summary(fast, results)
    roofline["float32_channels_last"] = fast_summary(fast_float32, results)
    scaling = scaling_curves(cfg, dev, case)
    for name, point in scaling["points"].items():
        log(f"{name:<26} {point['median_ms']:12.3f} ms  (n={point['n']})")

    def median(component: str) -> float | None:
        r = results.get(component)
        return r.timing.median_ms if r is not None else None

    head: dict[str, Any] = {k: median(c) for k, c in HEADLINE.items()}
    head.update({k: median(c) for k, c in GSN_HEADLINE.items() if c in results})
    ours = head["localization_pf_ms"]
    for key, other in RATIOS:
        if other in head:
            head[key] = head[other] / ours if ours and head[other] is not None else None
    env = environment(dev)
    head = {k: (round(v, 4) if isinstance(v, float) else v) for k, v in head.items()}
    head.update(device=env["device"], threads=env["threads"], cpu_model=env["cpu_model"])
    env["process_max_rss_mb"] = round(process_max_rss_mb(), 1)
    return {"bench": head, "components": {k: r.to_dict() for k, r in results.items()}, "scaling": scaling,
            "roofline": roofline,
            "environment": env,
            "notes": [f"models: {UNTRAINED_NOTE}",
                      "localization_pf_step, loc_nerf_step and optim_step run on the CPU on the same frame, map and "
                      "start pose (ratios measured in this run)",
                      "*_gsn: the rendering baselines again with the renderer at GSN's sizes (configs/paper.yaml's "
                      "8 layers x 128, 64 samples; bench.gsn_renderer): their cost is their renderer's, ours renders "
                      "nothing",
                      "navigation: nav_decide* time Navigator.decide (the localizer excluded), nav_act_plan "
                      "Navigator.act (RNR-Nav's localizer step with the particle filter included); goal_check* "
                      "locate one goal image after its heatmap (RNR-Nav + goal check)"],
            "profile": {"warmup": cfg.bench.warmup, "repeats": cfg.bench.repeats,
                        "max_seconds": cfg.bench.max_seconds, "min_repeats": cfg.bench.min_repeats},
            "seconds": round(time.perf_counter() - t0, 2)}


def markdown_table(report: dict[str, Any]) -> str:
    """The components' medians, percentiles, repeats and peak memory as a Markdown table."""
    def cell(v: Any, nd: int = 2) -> str:
        return "–" if v is None else f"{v:.{nd}f}"

    env = report["environment"]
    native = {True: "native", False: "emulated", None: "unknown"}[env.get("cpu_bfloat16_native")]
    rows = [f"Benchmark on {env['cpu_model']} ({env.get('cpu_capability', '?')}; bfloat16 {native}), "
            f"{env['threads']} torch thread(s), device {env['device']}; {report['notes'][0]}.", "",
            "| component | median (ms) | p10 (ms) | p90 (ms) | n | peak (MB) | device |",
            "|:--|--:|--:|--:|--:|--:|:--|"]
    for name, c in report["components"].items():
        rows.append(f"| {name} | {cell(c['median_ms'], 3)} | {cell(c['p10_ms'], 3)} | {cell(c['p90_ms'], 3)} | "
                    f"{c['n']} | {cell(c['peak_mb'], 1)} | {c['device']} |")
    b = report["bench"]
    rows += ["", "| headline | value |", "|:--|--:|"]
    for key in (*HEADLINE, *GSN_HEADLINE, *(k for k, _ in RATIOS)):
        if key in b:
            rows.append(f"| {key} | {cell(b[key], 3)} |")
    roof = report.get("roofline") or {}
    if roof.get("widths"):
        rows += ["", f"Encoder alone on one frame against a float32 matmul at {roof['matmul_gflops']} GFLOP/s "
                 "(the practical peak of these threads):", "",
                 "| encoder width | GFLOP / frame | ms | GFLOP/s | share of matmul rate |", "|--:|--:|--:|--:|--:|"]
        for width, w in roof["widths"].items():
            mark = " (configured)" if int(width) == roof.get("encoder_width") else ""
            rows.append(f"| {width}{mark} | {w['gflop']:.3f} | {w['ms']:.3f} | {w['gflops']:.1f} | "
                        f"{w['gflops'] / roof['matmul_gflops']:.2f} |")
    fast = roof.get("bfloat16") or {}
    if fast:
        emulated = (" (bfloat16 is emulated on this CPU: slower, not faster)"
                    if env.get("cpu_bfloat16_native") is False else "")
        rows += ["", "bfloat16 + channels-last encoder (rnr.inference.fast_encoder; the stages use it with "
                 f"`inference.dtype: bfloat16, channels_last: true`){emulated}: "
                 f"F_reg {cell(fast.get('f_reg_fast_bfloat16'), 3)} ms (x{cell(fast.get('f_reg_ms_speedup'))} "
                 f"faster), localization step w/ PF {cell(fast.get('localization_pf_step_fast_bfloat16'), 3)} ms "
                 f"(x{cell(fast.get('localization_pf_ms_speedup'))}); latent cosine to float32 min "
                 f"{cell(fast.get('latent_cos_min'), 4)}, median {cell(fast.get('latent_cos_median'), 5)}."]
    fast32 = roof.get("float32_channels_last") or {}
    if fast32:
        rows += ["", "float32 + channels-last encoder (`inference.channels_last: true`; no rounding beyond float32's): "
                 f"F_reg {cell(fast32.get('f_reg_fast_float32'), 3)} ms (x{cell(fast32.get('f_reg_ms_speedup'))} "
                 f"faster), localization step w/ PF {cell(fast32.get('localization_pf_step_fast_float32'), 3)} ms "
                 f"(x{cell(fast32.get('localization_pf_ms_speedup'))}); latent cosine to the default layout min "
                 f"{cell(fast32.get('latent_cos_min'), 6)}."]
    s = report["scaling"]
    rows += ["", "| scaling | fit |", "|:--|:--|"]
    ms = s["map_size"]
    if ms.get("heatmap"):
        h = ms["heatmap"]
        rows.append(f"| heatmap vs map area U^2 (U = {ms['sides']}) | exponent {h['fit_vs_area']['exponent']:.2f}; "
                    f"t / (A log A) = {h['ratio_to_area_log_area']}; within A log A: {h['within_area_log_area']} |")
    for key, label in (("rotations", "heatmap vs rotations R"), ("particles", "filter update vs particles"),
                       ("frames", "mapping vs frames")):
        fit = s[key].get("fit")
        if fit:
            rows.append(f"| {label} ({s[key][key]}) | exponent {fit['exponent']:.2f} (r² {fit['r2']:.3f}) |")
    return "\n".join(rows) + "\n"
