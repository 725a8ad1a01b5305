"""Benchmarks of the parts of one localization step and of the particle filter.

A step of the correlation localizer (Section IV-B) on the benchmark scene: the query frame's encoder
pass, its query map (encoder + egocentric registration), F_q, the R rotations, the FFT correlation with
the cached key spectrum, F_E (+ mask and log-softmax), the whole heatmap, and the particle filter's
predict + update.  The key side (F_k and its spectrum) is built once per map and timed separately.
Everything but the filter runs on ``device``; the filter is float64 on the CPU by design.

The localization modules are imported inside the functions: they are optional to the rest of the bench.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from rnr.bench.components import ComponentResult, _device, time_call
from rnr.bench.inputs import UNTRAINED_NOTE, BenchInputs, bench_inputs, build_map, fresh_encoder, map_frames
from rnr.config import Config
from rnr.localization.correlation import correlate_fft, normalise_scores
from rnr.localization.heatmap import Heatmap
from rnr.localization.net import LocalizationNet
from rnr.localization.particle_filter import ParticleFilter
from rnr.localization.pose import body_delta, camera_tilt, planar_pose
from rnr.localization.query import egocentric_poses, query_grid, query_map
from rnr.localization.rotation import rotate_queries
from rnr.mapping import GlobalMap, MapEncoder, backproject_frames, pixel_position_encoding, registration_mask
from rnr.training.localizer import method_variant

QUERY_FRAME_OFFSET = 5
"""The query frame is this many frames after the first map frame (not a map frame by default)."""


def localizer_rotation(cfg: Config) -> str:
    """The proposed localizer's rotation rule, as ``train_localizer`` trains it (``localization.proposed_rotation``)."""
    return method_variant(cfg, "proposed")[1]


def make_net(cfg: Config, device: torch.device, rotations: int | None = None) -> Any:
    """A seeded, untrained ``LocalizationNet`` of the configured sizes (``rotations`` overrides R)."""
    loc = cfg.localizer if rotations is None else dataclasses.replace(cfg.localizer, rotations=rotations)
    torch.manual_seed(cfg.data_seed)
    return LocalizationNet(loc, cfg.model.encoder.latent_dim, localizer_rotation(cfg)).to(device).eval()


@dataclass
class LocalizationCase:
    """The inputs of one localization step: scene map, key map, query frame and its query map."""

    inputs: BenchInputs
    encoder: MapEncoder
    gmap: GlobalMap
    net: Any
    key: Any
    query_index: int
    rgb: torch.Tensor
    depth: torch.Tensor
    K: torch.Tensor
    tilt: Any
    qmap: Any
    device: torch.device

    @property
    def frame(self) -> tuple[np.ndarray, np.ndarray]:
        """The query frame as a robot gives it: rgb [H, W, 3] uint8, depth [H, W] float32 metres."""
        i = self.query_index
        return self.inputs.rgb[i], self.inputs.depth[i]


@torch.no_grad()
def localization_case(cfg: Config, device: torch.device) -> LocalizationCase:
    """The scene map from its map frames, the key map of an untrained net, and one query frame."""
    inputs = bench_inputs(cfg)
    encoder = fresh_encoder(cfg, device)
    frames = map_frames(inputs)
    gmap = build_map(encoder, inputs, frames, device)
    net = make_net(cfg, device)
    key = net.key_map(gmap.latents(), gmap.N, gmap.grid.origin_xy, gmap.grid.cell_size)
    q = int(min(frames[0] + QUERY_FRAME_OFFSET, inputs.n_frames - 1))
    rgb, depth, _, K = inputs.tensors([q], device)
    tilt = camera_tilt(inputs.poses[q])
    qmap = query_map(encoder, rgb, depth, K, [tilt], cfg.localizer.window, cfg.model.map)
    return LocalizationCase(inputs, encoder, gmap, net, key, q, rgb, depth, K, tilt, qmap, device)


def _sizes(cfg: Config, case: LocalizationCase) -> dict[str, Any]:
    u0, v0, h, w = case.key.box
    loc = cfg.localizer
    return {"map_size": case.gmap.grid.size, "key_box": [h, w], "fft_size": int(case.key.spectrum.shape[-2]),
            "window": loc.window, "rotations": loc.rotations, "feature_dim": loc.feature_dim,
            "rotate_features": loc.rotate_features, "rotation": case.net.rotation}


def _result(name: str, timing: Any, cfg: Config, case: LocalizationCase, note: str) -> ComponentResult:
    return ComponentResult(name, timing, str(case.device), _sizes(cfg, case), f"{note}; {UNTRAINED_NOTE}")


# --------------------------------------------------------------------------- the parts of one step


def localization_parts(cfg: Config, device: torch.device | str | None = None,
                       case: LocalizationCase | None = None) -> list[ComponentResult]:
    """Every part of one localization step, the whole heatmap, and the key map (once per map)."""
    dev = _device(cfg, device)
    case = case or localization_case(cfg, dev)
    net, key, qm, loc = case.net, case.key, case.qmap, cfg.localizer
    R = loc.rotations
    out: list[ComponentResult] = []
    no_grad = torch.no_grad()

    # encoder alone (the positional encoding of the egocentric points is prepared outside the timing)
    grid = query_grid(loc.window, cfg.model.map.cell_size)
    pose = egocentric_poses([case.tilt]).to(dev)
    points = backproject_frames(case.depth, case.K, pose)
    mask = registration_mask(points, case.depth, grid, cfg.model.map)
    enc = case.encoder
    position = (pixel_position_encoding(points, grid.origin_xy, grid.cell_size, enc.pe_bands, mask) if enc.pe
                else None)
    depth4 = case.depth.unsqueeze(1)
    with no_grad:
        out.append(_result("loc_encoder", time_call(cfg, lambda: enc(case.rgb, depth4, position)), cfg, case,
                           "encoder of the query frame (positional encoding precomputed)"))
        out.append(_result("loc_query_map", time_call(cfg, lambda: query_map(
            enc, case.rgb, case.depth, case.K, [case.tilt], loc.window, cfg.model.map)), cfg, case,
            "query map M_q: back-projection, encoder and egocentric registration (encoder included)"))
        observed = (qm.N > 0).to(qm.M.dtype)[:, None]
        x_q = torch.cat([qm.M, observed], 1)
        if loc.rotate_features:
            out.append(_result("loc_f_q", time_call(cfg, lambda: net.f_q(x_q)), cfg, case,
                               "F_q U-Net on the query map (once: rotate_features)"))
            G = net.f_q(x_q)
            out.append(_result("loc_rotations", time_call(cfg, lambda: rotate_queries(G, qm.N, R, net.rotation)),
                               cfg, case, f"{net.rotation} rotation of the F_q features to R yaws"))
        else:
            out.append(_result("loc_rotations", time_call(cfg, lambda: rotate_queries(qm.M, qm.N, R, net.rotation)),
                               cfg, case, f"{net.rotation} rotation of the query map to R yaws"))
            M_r, N_r = rotate_queries(qm.M, qm.N, R, net.rotation)
            b, d, w = qm.M.shape[0], qm.M.shape[1], qm.M.shape[-1]
            x_r = torch.cat([M_r, (N_r > 0).to(qm.M.dtype)[:, :, None]], 2).reshape(b * R, d + 1, w, w)
            out.append(_result("loc_f_q", time_call(cfg, lambda: net.f_q(x_r)), cfg, case,
                               "F_q U-Net on the R rotated query maps"))
        T, valid = net.templates(qm.M, qm.N)
        _, _, h, w = key.box
        out.append(_result("loc_correlation", time_call(
            cfg, lambda: normalise_scores(correlate_fft(key.spectrum, T, (h, w)), valid)), cfg, case,
            "FFT correlation of the R templates with the cached key spectrum, normalised"))
        scores = normalise_scores(correlate_fft(key.spectrum, T, (h, w)), valid)
        out.append(_result("loc_f_e", time_call(cfg, lambda: net.head(scores)), cfg, case,
                           "F_E head over the R x h x w score volume (key box)"))
        out.append(_result("loc_heatmap", time_call(cfg, lambda: net(key, qm.M, qm.N)), cfg, case,
                           "the whole log heatmap from the query map: F_q, rotations, correlation, F_E, softmax"))
        M, N = case.gmap.latents(), case.gmap.N
        origin, cell = case.gmap.grid.origin_xy, case.gmap.grid.cell_size
        out.append(_result("loc_key_map", time_call(cfg, lambda: net.key_map(M, N, origin, cell)), cfg, case,
                           "key side, once per map: search area, F_k on the observed box, its FFT spectrum"))
    return out


def scene_heatmap(case: LocalizationCase) -> Any:
    """The ``Heatmap`` of the case's query frame (the untrained net's output) on the CPU."""
    with torch.no_grad():
        log_prob = case.net(case.key, case.qmap.M, case.qmap.N)[0]
    grid = case.gmap.grid
    return Heatmap(log_prob.float().cpu(), grid.origin_xy, grid.cell_size)


def particle_filter_update(cfg: Config, particles: int | None = None, device: torch.device | str | None = None,
                           case: LocalizationCase | None = None) -> ComponentResult:
    """``ParticleFilter.predict(delta)`` + ``update(heatmap)`` for ``particles`` (default
    ``particle_filter.particles``) on the query frame's heatmap, the filter running on from step to step."""
    dev = _device(cfg, device)
    case = case or localization_case(cfg, dev)
    heatmap = scene_heatmap(case)
    n = cfg.particle_filter.particles if particles is None else int(particles)
    pf = ParticleFilter(dataclasses.replace(cfg.particle_filter, particles=n), cfg.data_seed)
    pf.initialise(heatmap)
    i = case.query_index
    delta = body_delta(planar_pose(case.inputs.poses[i - 1]), planar_pose(case.inputs.poses[i]))

    def run() -> None:
        pf.predict(delta)
        pf.update(heatmap)

    timing = time_call(cfg, run)
    return ComponentResult(f"pf_update_{n}", timing, "cpu",
                           {"particles": n, "heatmap": [heatmap.R, heatmap.U, heatmap.V]},
                           "predict + update (trilinear lookup, AMCL injection, systematic resampling), float64 "
                           f"on the CPU; the heatmap of an untrained localizer ({UNTRAINED_NOTE})")
