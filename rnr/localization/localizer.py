"""RNR-Nav's online localizer: correlation heatmaps (Section IV-B), optionally tracked by the particle filter (eq. 9).

Per frame: the query map of the RGB-D frame (frozen encoder, egocentric, known tilt), the log heatmap
on the cached key map, then either its argmax (correlation only) or a particle-filter step: the first
frame with valid depth initialises the particles from the heatmap, later ones predict with the
odometry and update with the heatmap.  A frame without valid depth is predict-only (correlation only:
the last estimate dead-reckoned with the odometry).  Implements ``rnr.localization.api.Localizer``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch
from torch import Tensor

from rnr.config import LocalizerConfig, ParticleFilterConfig
from rnr.localization.api import Estimate, check_odometry, has_valid_depth
from rnr.localization.heatmap import Heatmap
from rnr.localization.net import KeyMap, LocalizationNet, load_localization_net
from rnr.localization.particle_filter import ParticleFilter
from rnr.localization.pose import CameraTilt, apply_delta, wrap_angle
from rnr.localization.query import query_map
from rnr.mapping import GlobalMap, MapEncoder


def heatmap_covariance(hm: Heatmap) -> tuple[np.ndarray, np.ndarray]:
    """Mean (x, y, alpha) [3] and covariance [3, 3] of the pose distribution of a heatmap (circular yaw).

    From three marginals of the [R, U, V] volume (p(u, v), p(r, u), p(r, v)), one pass each; equal to
    :func:`heatmap_covariance_reference`, which forms every product over the whole volume."""
    p = torch.exp(hm.log_prob.double())
    p = p / p.sum()
    x0, y0 = hm.origin_xy
    xs = x0 + (torch.arange(hm.U, dtype=torch.float64) + 0.5) * hm.cell_size
    ys = y0 + (torch.arange(hm.V, dtype=torch.float64) + 0.5) * hm.cell_size
    p_uv, p_ru, p_rv = p.sum(0), p.sum(2), p.sum(1)
    pu, pv, pr = p_uv.sum(1), p_uv.sum(0), p_ru.sum(1)
    mx, my = float((pu * xs).sum()), float((pv * ys).sum())
    a = hm.angles
    ma = math.atan2(float((pr * torch.sin(a)).sum()), float((pr * torch.cos(a)).sum()))
    dx, dy, da = xs - mx, ys - my, wrap_angle(a - ma)
    cxx, cyy, caa = float((pu * dx * dx).sum()), float((pv * dy * dy).sum()), float((pr * da * da).sum())
    cxy = float((p_uv * dx[:, None] * dy[None, :]).sum())
    cxa = float((p_ru * da[:, None] * dx[None, :]).sum())
    cya = float((p_rv * da[:, None] * dy[None, :]).sum())
    cov = np.array([[cxx, cxy, cxa], [cxy, cyy, cya], [cxa, cya, caa]])
    return np.array([mx, my, ma]), cov


def heatmap_covariance_reference(hm: Heatmap) -> tuple[np.ndarray, np.ndarray]:
    """Plain version of :func:`heatmap_covariance`: every moment as a sum over the whole volume."""
    p = torch.exp(hm.log_prob.double())
    p = p / p.sum()
    x0, y0 = hm.origin_xy
    xs = x0 + (torch.arange(hm.U, dtype=torch.float64) + 0.5) * hm.cell_size
    ys = y0 + (torch.arange(hm.V, dtype=torch.float64) + 0.5) * hm.cell_size
    pu, pv, pr = p.sum((0, 2)), p.sum((0, 1)), p.sum((1, 2))
    mx, my = float((pu * xs).sum()), float((pv * ys).sum())
    a = hm.angles
    ma = math.atan2(float((pr * torch.sin(a)).sum()), float((pr * torch.cos(a)).sum()))
    da = wrap_angle(a - ma)
    terms = [(xs - mx)[None, :, None], (ys - my)[None, None, :], da[:, None, None]]
    cov = np.array([[float((p * (terms[i] * terms[j])).sum()) for j in range(3)] for i in range(3)])
    return np.array([mx, my, ma]), cov


class CorrelationLocalizer:
    """Correlation localizer on one key map: ``heatmap(...)``, ``reset(...)`` and ``step(...)``.

    ``encoder``: the frozen map encoder of the map's variant; ``net``: a trained ``LocalizationNet``;
    ``global_map``: the key map (its ``cfg`` gives the registration filter and cell size); ``K`` [3, 3]
    the intrinsics of the frames; ``pf_cfg`` None = correlation only; ``tilt`` the default known
    camera height / pitch / roll (a robot's mount); ``extra_likelihood(depth, tilt)`` (optional, with the
    filter) returns a further per-particle log-likelihood ``f(particles [N, 3]) -> [N]`` of the frame that
    the filter adds to the heatmap's (e.g. the depth against an occupancy map), or None for none;
    ``recovery_at_known_start`` False: a filter started at a known pose (``reset(initial)``) does not inject
    particles from the heatmap (``ParticleFilter.recovery``); ``reset()`` without a pose turns it back on.
    """

    def __init__(self, encoder: MapEncoder, net: LocalizationNet, global_map: GlobalMap, K: np.ndarray,
                 cfg: LocalizerConfig, pf_cfg: ParticleFilterConfig | None = None, seed: int = 0,
                 tilt: CameraTilt | None = None,
                 extra_likelihood: Callable[[np.ndarray, CameraTilt], Callable[[Tensor], Tensor] | None] | None = None,
                 recovery_at_known_start: bool = True):
        if (encoder.weight, encoder.pe) != (global_map.weight, global_map.pe):
            raise ValueError(f"the encoder (weight={encoder.weight}, pe={encoder.pe}) is not the one the map was "
                             f"built with (weight={global_map.weight}, pe={global_map.pe})")
        if net.latent_dim != global_map.latent_dim or net.cfg.window != cfg.window or \
                net.cfg.rotations != cfg.rotations:
            raise ValueError("the localization net does not match the map's latent size or the configured "
                             "window / rotations")
        self.encoder = encoder.eval().requires_grad_(False)
        self.net = net.eval().requires_grad_(False)
        self.map_cfg = global_map.cfg
        self.cfg = cfg
        self.K = torch.as_tensor(np.asarray(K, dtype=np.float32))
        if self.K.shape != (3, 3):
            raise ValueError(f"K must be [3, 3], got {tuple(self.K.shape)}")
        self.tilt = tilt
        with torch.no_grad():
            self.key: KeyMap = net.key_map(global_map.latents(), global_map.N, global_map.grid.origin_xy,
                                           global_map.grid.cell_size)
        self.filter = ParticleFilter(pf_cfg, seed) if pf_cfg is not None else None
        self.extra_likelihood = extra_likelihood
        self.recovery_at_known_start = recovery_at_known_start
        self.last: np.ndarray | None = None

    def heatmap(self, rgb: np.ndarray, depth: np.ndarray, tilt: CameraTilt | None = None) -> Heatmap:
        """The pose heatmap of one frame: ``rgb`` [H, W, 3] uint8, ``depth`` [H, W] float32 metres."""
        return self.match(rgb, depth, tilt)[0]

    @torch.no_grad()
    def match(self, rgb: np.ndarray, depth: np.ndarray, tilt: CameraTilt | None = None) -> tuple[Heatmap, float]:
        """(heatmap, match score) of one frame.  The score is the log-sum-exp of F_E's logits over the search
        area minus the log of its size: how strongly the frame matches the map anywhere, which the
        heatmap's softmax divides out (a frame from elsewhere scores low everywhere)."""
        tilt = self._tilt(tilt)
        rgb = np.asarray(rgb)
        depth = np.asarray(depth, dtype=np.float32)
        if rgb.ndim != 3 or rgb.shape[2] != 3 or depth.shape != rgb.shape[:2]:
            raise ValueError(f"rgb must be [H, W, 3] and depth [H, W] of the same frame, got {rgb.shape} and "
                             f"{depth.shape}")
        rgb_t = torch.tensor(rgb).permute(2, 0, 1)[None].float() / 255.0  # a copy: inputs may be read-only views
        q = query_map(self.encoder, rgb_t, torch.tensor(depth)[None], self.K, [tilt], self.cfg.window,
                      self.map_cfg)
        logits = self.net.logits_box(self.key, q.M, q.N)  # [1, R, h, w]
        log_z = torch.logsumexp(logits.flatten(1), dim=1)
        log_prob = logits - log_z[:, None, None, None]
        u0, v0, h, w = self.key.box
        full = log_prob.new_full((1, log_prob.shape[1], *self.key.shape), -torch.inf)
        full[:, :, u0:u0 + h, v0:v0 + w] = log_prob
        score = float(log_z[0]) - math.log(logits.shape[1] * int(self.key.area_box.sum()))
        return Heatmap(full[0].float(), self.key.origin_xy, self.key.cell_size), score

    def reset(self, initial: np.ndarray | None = None) -> None:
        """Forget the track; with ``initial`` (x, y, alpha) the filter starts around it (a cell, a yaw bin)."""
        self.last = None
        if initial is not None:
            initial = np.asarray(initial, dtype=np.float64)
            if initial.shape != (3,) or not np.isfinite(initial).all():
                raise ValueError(f"initial pose must be finite (x, y, alpha), got {initial!r}")
            self.last = initial.copy()
        if self.filter is not None:
            self.filter.reset()
            self.filter.recovery = initial is None or self.recovery_at_known_start
            if initial is not None:
                self.filter.initialise_at(initial, self.key.cell_size, 2 * math.pi / self.cfg.rotations)

    def step(self, rgb: np.ndarray, depth: np.ndarray, odometry_delta: np.ndarray | None,
             tilt: CameraTilt | None = None) -> Estimate:
        """One frame in, one estimate out (``Estimate.ms`` = this call's wall time)."""
        t0 = time.perf_counter()
        delta = check_odometry(odometry_delta)
        valid = has_valid_depth(depth, self.map_cfg.max_depth_m)
        if self.filter is not None:
            est = self._filter_step(rgb, depth, delta, tilt, valid)
        elif valid:
            hm = self.heatmap(rgb, depth, tilt)
            best = hm.argmax()
            _, cov = heatmap_covariance(hm)
            est = Estimate(x=float(best[0]), y=float(best[1]), yaw=float(best[2]), covariance=cov)
        else:
            est = self._dead_reckoning(delta)
        if np.isfinite(est.xya).all():
            self.last = est.xya
        est.ms = (time.perf_counter() - t0) * 1000.0
        return est

    # ------------------------------------------------------------------ internals
    def _tilt(self, tilt: CameraTilt | None) -> CameraTilt:
        tilt = tilt if tilt is not None else self.tilt
        if tilt is None:
            raise ValueError("no camera tilt: pass tilt= to step/heatmap or a default tilt to CorrelationLocalizer")
        return tilt

    def _dead_reckoning(self, delta: np.ndarray | None) -> Estimate:
        if self.last is None:
            return Estimate(x=math.nan, y=math.nan, yaw=math.nan, predict_only=True)
        pose = apply_delta(self.last, delta) if delta is not None else self.last
        return Estimate(x=float(pose[0]), y=float(pose[1]), yaw=float(pose[2]), predict_only=True)

    def _filter_step(self, rgb, depth, delta, tilt, valid: bool) -> Estimate:
        pf = self.filter
        if not valid:
            if not pf.initialised:
                return self._dead_reckoning(delta)
            pf.predict(delta)
            est = pf.estimate()
            est.predict_only = True
            return est
        hm = self.heatmap(rgb, depth, tilt)
        if pf.initialised:
            pf.predict(delta)
            extra = None if self.extra_likelihood is None else self.extra_likelihood(depth, self._tilt(tilt))
            pf.update(hm, extra)
        else:
            pf.initialise(hm)
        return pf.estimate()


def load_localizer(model_path: Path, encoder: MapEncoder, global_map: GlobalMap, K: np.ndarray,
                   cfg: LocalizerConfig, pf_cfg: ParticleFilterConfig | None = None, seed: int = 0,
                   tilt: CameraTilt | None = None) -> CorrelationLocalizer:
    """A :class:`CorrelationLocalizer` with the net trained by ``train_localizer`` (read with weights_only=True)."""
    net, _ = load_localization_net(Path(model_path), cfg)
    return CorrelationLocalizer(encoder, net, global_map, K, cfg, pf_cfg, seed, tilt)
