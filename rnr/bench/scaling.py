"""Scaling curves: localization against map size, rotations and particles; mapping against frames.

The map-size and rotation curves use fully observed key maps (unit-norm random latents, N = 1 on every
cell), so F_k's box, the FFT and F_E cover the whole U x U map: the worst case of a map of that size
(a real scene's key box is its observed part only).  The query is the benchmark scene's query map.

Fits: ``fit_power_law`` gives the exponent k of t ~ c x^k (least squares in log-log); for the map size
x is the area A = U^2, and ``area_log_area_ratio`` divides each time by A log A (normalised to the
smallest map): ratios that do not grow mean the cost grows no faster than A log A, the FFT's bound.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import torch

from rnr.bench.components import ComponentResult, _device, mapping, time_call
from rnr.bench.localization import (
    LocalizationCase,
    localization_case,
    make_net,
    particle_filter_update,
)
from rnr.config import Config


def fit_power_law(x: np.ndarray | list[float], t: np.ndarray | list[float]) -> dict[str, float]:
    """Least-squares fit of ``log t = log c + k log x`` over positive points -> {exponent k, coefficient c, r2}.

    ValueError with fewer than two distinct positive x.
    """
    x, t = np.asarray(x, np.float64), np.asarray(t, np.float64)
    keep = (x > 0) & (t > 0) & np.isfinite(x) & np.isfinite(t)
    lx, lt = np.log(x[keep]), np.log(t[keep])
    if len(np.unique(lx)) < 2:
        raise ValueError(f"fit_power_law: need two distinct positive x, got {x.tolist()}")
    k, logc = np.polyfit(lx, lt, 1)
    pred = logc + k * lx
    ss_tot = float(((lt - lt.mean()) ** 2).sum())
    r2 = 1.0 - float(((lt - pred) ** 2).sum()) / ss_tot if ss_tot > 0 else 1.0
    return {"exponent": float(k), "coefficient": float(math.exp(logc)), "r2": r2}


def area_log_area(side: np.ndarray | list[float]) -> np.ndarray:
    """A log A of square maps of ``side`` cells (A = side^2, natural log)."""
    area = np.asarray(side, np.float64) ** 2
    return area * np.log(area)


def area_log_area_ratio(side: np.ndarray | list[float], t: np.ndarray | list[float]) -> np.ndarray:
    """``t / (A log A)`` normalised to the first map: [n] (1 at the smallest map)."""
    r = np.asarray(t, np.float64) / area_log_area(side)
    return r / r[0]


def map_size_summary(sides: list[int], times: list[float]) -> dict[str, Any]:
    """The exponent against the area, the A log A ratios and whether cost grows no faster than A log A
    (every ratio after the first at most 1.1: 10 % allowance for timing noise)."""
    ratio = area_log_area_ratio(sides, times)
    return {"fit_vs_area": fit_power_law(np.asarray(sides, np.float64) ** 2, times),
            "ratio_to_area_log_area": [round(float(r), 4) for r in ratio],
            "within_area_log_area": bool(np.all(ratio[1:] <= 1.1))}


def full_key_map(cfg: Config, side: int, device: torch.device) -> tuple[torch.Tensor, torch.Tensor]:
    """A fully observed key map: unit-norm latents M [D, side, side] (seeded) and N = 1 [side, side]."""
    g = torch.Generator().manual_seed(cfg.data_seed)
    M = torch.randn(cfg.model.encoder.latent_dim, side, side, generator=g)
    M = M / M.norm(dim=0, keepdim=True)
    return M.to(device), torch.ones(side, side, device=device)


@torch.no_grad()
def heatmap_at(cfg: Config, case: LocalizationCase, side: int, rotations: int | None, device: torch.device
               ) -> tuple[ComponentResult, ComponentResult]:
    """Per-step heatmap time and the key map (once per map) time on a fully observed ``side`` x ``side`` map."""
    net = make_net(cfg, device, rotations)
    M, N = full_key_map(cfg, side, device)
    cell = cfg.model.map.cell_size
    key = net.key_map(M, N, (0.0, 0.0), cell)
    qm = case.qmap
    R = net.cfg.rotations
    sizes = {"map_size": side, "rotations": R, "fft_size": int(key.spectrum.shape[-2]), "window": net.cfg.window}
    step = time_call(cfg, lambda: net(key, qm.M, qm.N))
    once = time_call(cfg, lambda: net.key_map(M, N, (0.0, 0.0), cell))
    note = "fully observed key map; untrained weights"
    return (ComponentResult(f"heatmap_U{side}_R{R}", step, str(device), sizes, note),
            ComponentResult(f"key_map_U{side}_R{R}", once, str(device), sizes, note))


def scaling_curves(cfg: Config, device: torch.device | str | None = None,
                   case: LocalizationCase | None = None) -> dict[str, Any]:
    """All four curves with their fits; every point's timing under ``points``."""
    dev = _device(cfg, device)
    case = case or localization_case(cfg, dev)
    b = cfg.bench
    out: dict[str, Any] = {"points": {}}

    def keep(res: ComponentResult) -> float:
        out["points"][res.name] = res.to_dict()
        return res.timing.median_ms

    step_ms, key_ms = [], []
    for side in b.map_sizes:
        step, once = heatmap_at(cfg, case, side, None, dev)
        step_ms.append(keep(step))
        key_ms.append(keep(once))
    out["map_size"] = {"sides": list(b.map_sizes), "rotations": cfg.localizer.rotations,
                       "heatmap_ms": step_ms, "key_map_ms": key_ms,
                       "heatmap": map_size_summary(b.map_sizes, step_ms) if len(b.map_sizes) > 1 else {},
                       "key_map": map_size_summary(b.map_sizes, key_ms) if len(b.map_sizes) > 1 else {}}
    rot_ms = [keep(heatmap_at(cfg, case, cfg.model.map.size, r, dev)[0]) for r in b.rotations]
    out["rotations"] = {"rotations": list(b.rotations), "map_size": cfg.model.map.size, "heatmap_ms": rot_ms,
                        "fit": fit_power_law(b.rotations, rot_ms) if len(b.rotations) > 1 else {}}
    pf_ms = [keep(particle_filter_update(cfg, n, dev, case)) for n in b.particles]
    out["particles"] = {"particles": list(b.particles), "update_ms": pf_ms,
                        "fit": fit_power_law(b.particles, pf_ms) if len(b.particles) > 1 else {}}
    map_ms = [keep(mapping(cfg, n, dev)) for n in b.frames]
    out["frames"] = {"frames": list(b.frames), "mapping_ms": map_ms,
                     "fit": fit_power_law(b.frames, map_ms) if len(b.frames) > 1 else {}}
    return out

