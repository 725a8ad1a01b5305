"""The correlation localizer's networks: F_k, F_q (U-Nets), the correlation and F_E -> log heatmap [R, U, V].

Key side, once per map (:meth:`LocalizationNet.key_map` -> :class:`KeyMap`): F_k on the map latents
plus an observed-mask channel, zeroed on unobserved cells, and its FFT spectrum.  F_k runs on a box
around the observed cells whose margin is its receptive radius and whose corner sits on its pooling
grid, so the features equal those of the whole map (a test holds this); only the observed cells'
bounding box is kept (features are zero elsewhere), and the correlation and F_E run on that box only:
on a typical scene map that is a few hundred to a few thousand of the 128 x 128 cells.

Query side, per frame: the query map (``query.py``) to R rotated templates of F_q features, either
rotating the map first and running F_q R times (``rotate_features=False``, the paper's order), or
running F_q once and rotating its features with the same rule (``rotate_features=True``): weighted
(eq. 8) ``rot(F_q(M_q) * N_q) / rot(N_q)`` or plain ``rot(F_q(M_q))``.  Template cells outside the
rotated observed area are zeroed, and each rotation's scores are divided by its count of valid cells.

F_E: two 3x3x3 convolutions over the (R, U, V) volume (circular along R, zeros along U, V; computed as
2D convolutions of rolled yaw bins, held equal to ``F.conv3d``) added to a learned multiple of the
scores -> logits; cells outside the key map's search area (the convex
hull of its observed cells: a camera stands on floor that the map need not have seen) are -inf;
log-softmax jointly over R * U * V.
"""

from __future__ import annotations

import io
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
import torch.nn.functional as F
from skimage.morphology import convex_hull_image
from torch import Tensor, nn

from rnr.config import LocalizerConfig
from rnr.errors import DataError
from rnr.io.atomic import atomic_write_bytes
from rnr.io.tensor_files import check_integrity, read_tensor_file, with_integrity
from rnr.localization.correlation import correlate_direct, correlate_fft, fft_size, key_spectrum, normalise_scores
from rnr.localization.rotation import ROTATIONS, rotate_queries
from rnr.localization.unet import UNet
from rnr.model import Variant


def search_area(N: Tensor) -> Tensor:
    """Bool [U, V]: the convex hull of the observed cells (N > 0) of a key map ``N`` [U, V]."""
    observed = (N > 0).cpu().numpy()
    if not observed.any():
        raise ValueError("key map has no observed cell: nothing to localize against")
    return torch.from_numpy(convex_hull_image(observed) | observed).to(N.device)


@dataclass
class KeyMap:
    """F_k of one key map, cached: ``features`` [C, h, w] of the box ``box`` = (u0, v0, h, w) in map cells,
    their ``spectrum`` [C, P, P//2+1], the ``area`` [U, V] bool where the camera may be, and the grid."""

    features: Tensor
    spectrum: Tensor
    box: tuple[int, int, int, int]
    area: Tensor
    origin_xy: tuple[float, float]
    cell_size: float

    @property
    def shape(self) -> tuple[int, int]:
        """(U, V) of the whole key map."""
        return tuple(self.area.shape)

    @property
    def area_box(self) -> Tensor:
        """[h, w] bool: ``area`` inside the box."""
        u0, v0, h, w = self.box
        return self.area[u0:u0 + h, v0:v0 + w]


def feature_box(observed: Tensor, margin: int, align: int) -> tuple[int, int, int, int]:
    """(u0, v0, h, w): the observed cells' bounding box grown by ``margin``, its corner on multiples of ``align``,
    clipped to the map."""
    U, V = observed.shape
    us, vs = torch.nonzero(observed, as_tuple=True)
    u0 = max(0, int(us.min()) - margin) // align * align
    v0 = max(0, int(vs.min()) - margin) // align * align
    u1 = min(U, int(us.max()) + 1 + margin)
    v1 = min(V, int(vs.max()) + 1 + margin)
    return u0, v0, u1 - u0, v1 - v0


class LocalizationNet(nn.Module):
    """F_k, F_q and F_E of one localizer; ``rotation`` is ``"weighted"`` (RNR-Map++) or ``"plain"`` (RNR-Map)."""

    def __init__(self, cfg: LocalizerConfig, latent_dim: int, rotation: str):
        super().__init__()
        if rotation not in ROTATIONS:
            raise ValueError(f"unknown rotation {rotation!r}; expected one of {ROTATIONS}")
        self.cfg, self.latent_dim, self.rotation = cfg, latent_dim, rotation
        self.f_k = UNet(latent_dim + 1, cfg.feature_dim, cfg.unet_width, cfg.unet_levels)
        self.f_q = UNet(latent_dim + 1, cfg.feature_dim, cfg.unet_width, cfg.unet_levels)
        # F_E as 3x3x3 convolutions written as 2D convs over (U, V) of the 3 neighbouring yaw bins (rolled,
        # so circular along R): Conv2d is far faster than Conv3d on a CPU, and the result is the same.
        self.f_e = nn.ModuleList([nn.Conv2d(3, cfg.head_width, 3, padding=1),
                                  nn.Conv2d(cfg.head_width, 3, 3, padding=1)])
        self.score_scale = nn.Parameter(torch.tensor(10.0))

    # ------------------------------------------------------------------ key side
    def key_features(self, M: Tensor, N: Tensor) -> Tensor:
        """F_k(M, observed) * observed: ``M`` [D, U, V], ``N`` [U, V] -> [C, U, V] (the whole map; the reference)."""
        observed = (N > 0).to(M.dtype)
        return self.f_k(torch.cat([M, observed[None]], 0)[None])[0] * observed

    def key_map(self, M: Tensor, N: Tensor, origin_xy: tuple[float, float], cell_size: float) -> KeyMap:
        """The cached key side of map latents ``M`` [D, U, V] with weights ``N`` [U, V] on grid (origin, cell)."""
        if M.shape[0] != self.latent_dim or M.shape[1:] != N.shape:
            raise ValueError(f"key map M {tuple(M.shape)} / N {tuple(N.shape)} does not hold D={self.latent_dim} "
                             "latents on one grid")
        area = search_area(N)
        a0, b0, ah, aw = feature_box(N > 0, self.f_k.receptive_radius, self.f_k.alignment)
        feats = self.key_features(M[:, a0:a0 + ah, b0:b0 + aw], N[a0:a0 + ah, b0:b0 + aw])
        box = feature_box(N > 0, 0, 1)  # the observed cells' bounding box: features are zero outside it
        u0, v0, h, w = box
        feats = feats[:, u0 - a0:u0 - a0 + h, v0 - b0:v0 - b0 + w]
        P = fft_size(max(h, w), self.cfg.window)
        return KeyMap(feats, key_spectrum(feats, P), box, area, (float(origin_xy[0]), float(origin_xy[1])),
                      float(cell_size))

    # ------------------------------------------------------------------ query side
    def templates(self, M_q: Tensor, N_q: Tensor) -> tuple[Tensor, Tensor]:
        """Rotated F_q templates of query maps ``M_q`` [B, D, w, w], ``N_q`` [B, w, w] ->
        (templates [B, R, C, w, w] zero outside the valid cells, valid [B, R, w, w] float)."""
        R = self.cfg.rotations
        b, d, w, _ = M_q.shape
        if self.cfg.rotate_features:
            G = self.f_q(torch.cat([M_q, (N_q > 0).to(M_q.dtype)[:, None]], 1))
            T, N_r = rotate_queries(G, N_q, R, self.rotation)
        else:
            M_r, N_r = rotate_queries(M_q, N_q, R, self.rotation)
            x = torch.cat([M_r, (N_r > 0).to(M_q.dtype)[:, :, None]], 2).reshape(b * R, d + 1, w, w)
            T = self.f_q(x).view(b, R, -1, w, w)
        valid = (N_r > 0).to(T.dtype)
        return T * valid[:, :, None], valid

    # ------------------------------------------------------------------ F_E
    def head(self, scores: Tensor) -> Tensor:
        """F_E: normalised scores [B, R, h, w] -> logits [B, R, h, w]; two 3x3x3 convolutions over (R, U, V),
        circular along R, zero-padded along U and V, plus a learned multiple of the scores."""
        b, R, h, w = scores.shape
        x = torch.stack([torch.roll(scores, k, dims=1) for k in (1, 0, -1)], dim=2)  # x[:, r, k] = s[r - 1 + k]
        x = F.leaky_relu(self.f_e[0](x.reshape(b * R, 3, h, w)), 0.1)
        y = self.f_e[1](x).view(b, R, 3, h, w)  # y[:, r, k]: what bin r sends to bin r + 1 - k
        out = sum(torch.roll(y[:, :, k], 1 - k, dims=1) for k in range(3))
        return self.score_scale * scores + out

    def head_reference(self, scores: Tensor) -> Tensor:
        """``head`` as ``F.conv3d`` with circular padding along R (the reference)."""
        w1 = self.f_e[0].weight[:, None]  # [h, 1, 3 (dr), 3, 3]: input channel k of head() is bin r - 1 + k
        w2 = self.f_e[1].weight.permute(1, 0, 2, 3)[None]  # [1, h, 3 (dr), 3, 3]: output k reaches bin r + 1 - k
        x = F.pad(F.pad(scores[:, None], (1, 1, 1, 1, 0, 0)), (0, 0, 0, 0, 1, 1), mode="circular")
        x = F.leaky_relu(F.conv3d(x, w1, self.f_e[0].bias), 0.1)
        x = F.pad(F.pad(x, (1, 1, 1, 1, 0, 0)), (0, 0, 0, 0, 1, 1), mode="circular")
        out = F.conv3d(x, w2, self.f_e[1].bias.sum().view(1))[:, 0]
        return self.score_scale * scores + out

    def forward(self, key: KeyMap, M_q: Tensor, N_q: Tensor, *, direct: bool = False) -> Tensor:
        """Log heatmaps [B, R, U, V] of query maps ``M_q`` [B, D, w, w], ``N_q`` [B, w, w] on ``key``.

        ``direct`` correlates with ``F.conv2d`` instead of the FFT (the reference).  Cells outside
        ``key.area`` are -inf; each heatmap is a log-softmax over all R * U * V entries.
        """
        log_prob = self.log_heatmap_box(key, M_q, N_q, direct=direct)
        u0, v0, h, w = key.box
        full = log_prob.new_full((log_prob.shape[0], log_prob.shape[1], *key.shape), -torch.inf)
        full[:, :, u0:u0 + h, v0:v0 + w] = log_prob
        return full

    def log_heatmap_box(self, key: KeyMap, M_q: Tensor, N_q: Tensor, *, direct: bool = False) -> Tensor:
        """``forward`` inside ``key.box`` only: [B, R, h, w] (everything outside the box is -inf)."""
        logits = self.logits_box(key, M_q, N_q, direct=direct)
        return logits - torch.logsumexp(logits.flatten(1), dim=1)[:, None, None, None]

    def logits_box(self, key: KeyMap, M_q: Tensor, N_q: Tensor, *, direct: bool = False) -> Tensor:
        """F_E's logits inside ``key.box`` before the softmax: [B, R, h, w], -inf outside the search area.
        Their log-sum-exp says how well a query matches the map at all, which the softmax divides out."""
        T, valid = self.templates(M_q, N_q)
        u0, v0, h, w = key.box
        if direct:
            raw = torch.stack([correlate_direct(key.features, t) for t in T])
        else:
            raw = correlate_fft(key.spectrum, T, (h, w))
        scores = normalise_scores(raw, valid)
        logits = self.head_reference(scores) if direct else self.head(scores)
        return logits.masked_fill(~key.area_box, -torch.inf)


ARCHITECTURE = ("window", "rotations", "feature_dim", "unet_width", "unet_levels", "head_width", "rotate_features")
"""The localization fields a trained net's shape depends on (a saved net must agree with them)."""


# ---------------------------------------------------------------------------------------------- model files


def save_localizer(path: Path, net: LocalizationNet, method: str, variant: Variant, lc: LocalizerConfig) -> None:
    """Final weights and what they need (loads with ``weights_only=True``) with a content hash of both
    (``integrity``, :func:`rnr.io.atomic.with_integrity`: deterministic), written atomically."""
    buf = io.BytesIO()
    state = {k: v.detach().cpu() for k, v in net.state_dict().items()}
    torch.save(with_integrity({"state": state, "method": method, "variant": variant.tag, "rotation": net.rotation,
                               "latent_dim": net.latent_dim,
                               "architecture": {k: getattr(lc, k) for k in ARCHITECTURE}}), buf)
    atomic_write_bytes(path, buf.getvalue())


def load_localization_net(path: Path, lc: LocalizerConfig) -> tuple[LocalizationNet, dict[str, Any]]:
    """A trained net and its file's header (method, variant, rotation); refuses a damaged file (its content
    hash not matching, a NaN or inf weight) and another architecture."""
    blob = read_tensor_file(path, "localizer", "train_localizer")
    if not isinstance(blob, dict) or "state" not in blob or "architecture" not in blob:
        raise DataError(f"{path}: not a localizer of this project")
    check_integrity(path, blob)  # no hash (a file written before localizers carried one): finiteness only
    ours = {k: getattr(lc, k) for k in ARCHITECTURE}
    diffs = [f"localization.{k}: saved {blob['architecture'].get(k)!r}, configured {v!r}" for k, v in ours.items()
             if blob["architecture"].get(k) != v]
    if diffs:
        raise DataError(f"{path}: trained with another localizer architecture ({'; '.join(diffs)})")
    net = LocalizationNet(lc, int(blob["latent_dim"]), blob["rotation"])
    net.load_state_dict(blob["state"])
    net.eval()
    return net, {k: blob[k] for k in ("method", "variant", "rotation", "latent_dim")}


def load_localization_nets(localizer_dir: Path, lc: LocalizerConfig, keys: tuple[str, ...] = ("rnr_map", "proposed")
                           ) -> dict[str, LocalizationNet]:
    """The trained nets ``<localizer_dir>/<key>.pt`` of ``keys``, read once (a stage hands them to every method)."""
    return {key: load_localization_net(Path(localizer_dir) / f"{key}.pt", lc)[0] for key in keys}
