"""Global map fusion: running sums S = sum beta c [D, U, V] and N = sum beta [U, V]; M = S / N (eqs. 3, 7).

Summing the frames' S and N is the original RNR-Map's update M = (M_new N_new + M_old N_old) /
(N_new + N_old) without its repeated divisions, so the fused map does not depend on the order of
the frames.  A saved map records its grid, latent size and variant flags and refuses to load into
another configuration.
"""

from __future__ import annotations

import dataclasses
import io
from dataclasses import dataclass
from pathlib import Path

import torch
from torch import Tensor

from rnr.config import MapConfig
from rnr.errors import DataError
from rnr.io.atomic import atomic_write_bytes
from rnr.io.tensor_files import read_tensor_file
from rnr.mapping.registration import MapGrid

FORMAT_VERSION = 1


class MapConfigError(DataError):
    """A saved map was built with another grid, latent size, registration filter or variant.

    A :class:`rnr.errors.DataError` (and so a ValueError): stages report it as one clear line."""


# Softmax weights can leave a cell with a vanishing sum N (1e-30); S / N is then still a bounded
# average, but its gradient -S / N^2 overflows to inf and turns into NaN.  Dividing by at least
# this much keeps the gradient finite; such a cell's latent tends to 0, i.e. it counts as unseen.
MIN_CELL_WEIGHT = 1e-12


def weighted_map(S: Tensor, N: Tensor) -> Tensor:
    """M = S / N per cell, 0 where N = 0: ``S`` [..., D, U, V], ``N`` [..., U, V] -> [..., D, U, V].

    N is floored at :data:`MIN_CELL_WEIGHT` in the division (gradients stay finite)."""
    observed = (N > 0).unsqueeze(-3)
    return torch.where(observed, S / N.clamp_min(MIN_CELL_WEIGHT).unsqueeze(-3), torch.zeros_like(S))


@dataclass
class GlobalMap:
    """A scene's RNR-Map: sums ``S`` [D, U, V] and ``N`` [U, V] on ``grid``, built with ``cfg``
    (grid size, cell size, registration filter) by an encoder with ``weight`` / ``pe``."""

    grid: MapGrid
    cfg: MapConfig
    weight: bool
    pe: bool
    S: Tensor
    N: Tensor

    def __post_init__(self) -> None:
        if (self.grid.size, self.grid.cell_size) != (self.cfg.size, self.cfg.cell_size):
            raise MapConfigError(f"grid (size {self.grid.size}, cell {self.grid.cell_size}) does not match the map "
                                 f"config (size {self.cfg.size}, cell {self.cfg.cell_size})")
        u = self.cfg.size
        if self.S.ndim != 3 or self.S.shape[1:] != (u, u) or self.N.shape != (u, u):
            raise MapConfigError(f"S {tuple(self.S.shape)} / N {tuple(self.N.shape)} do not fit a {u} x {u} map")

    @classmethod
    def empty(cls, grid: MapGrid, cfg: MapConfig, latent_dim: int, *, weight: bool, pe: bool) -> GlobalMap:
        """A map with nothing registered yet."""
        u = grid.size
        return cls(grid, cfg, weight, pe, torch.zeros(latent_dim, u, u), torch.zeros(u, u))

    @property
    def latent_dim(self) -> int:
        return self.S.shape[0]

    @property
    def mask(self) -> Tensor:
        """N [U, V]: the summed weights (pixel counts without ``weight``) per cell."""
        return self.N

    def add(self, S_t: Tensor, N_t: Tensor) -> None:
        """Fuse local sums ``S_t`` [D, U, V] or [B, D, U, V] and ``N_t`` [U, V] or [B, U, V] (a batch is summed).

        The sums stay differentiable: build maps under ``torch.no_grad()`` unless training through them.
        """
        if S_t.ndim == 4:
            S_t, N_t = S_t.sum(dim=0), N_t.sum(dim=0)
        if S_t.shape != self.S.shape or N_t.shape != self.N.shape:
            raise ValueError(f"cannot add S {tuple(S_t.shape)}, N {tuple(N_t.shape)} to a map of "
                             f"S {tuple(self.S.shape)}, N {tuple(self.N.shape)}")
        self.S = self.S + S_t.to(self.S)
        self.N = self.N + N_t.to(self.N)

    def latents(self) -> Tensor:
        """M [D, U, V] = S / N, 0 on unobserved cells."""
        return weighted_map(self.S, self.N)

    def _header(self) -> dict:
        return {"format_version": FORMAT_VERSION, "origin_xy": list(self.grid.origin_xy), "latent_dim": self.latent_dim,
                "weight": self.weight, "pe": self.pe, **dataclasses.asdict(self.cfg)}

    def to_dict(self) -> dict:
        """Plain tensors, numbers and lists: ``torch.save`` it, ``torch.load(weights_only=True)`` reads it back."""
        return {**self._header(), "S": self.S.clone(), "N": self.N.clone()}

    @classmethod
    def from_dict(cls, data: dict, cfg: MapConfig, latent_dim: int, *, weight: bool, pe: bool) -> GlobalMap:
        """Rebuild a map saved by ``to_dict``; MapConfigError if it was built with another ``cfg``,
        ``latent_dim``, ``weight`` or ``pe`` (the message names every differing key)."""
        if data.get("format_version") != FORMAT_VERSION:
            raise MapConfigError(f"map format version {data.get('format_version')!r} != {FORMAT_VERSION}")
        expected = {"latent_dim": latent_dim, "weight": weight, "pe": pe, **dataclasses.asdict(cfg)}
        diffs = [f"{k}: saved {data.get(k)!r}, expected {v!r}" for k, v in expected.items() if data.get(k) != v]
        if diffs:
            raise MapConfigError("the saved map was built with another configuration: " + "; ".join(diffs))
        x0, y0 = data["origin_xy"]
        grid = MapGrid(origin_xy=(float(x0), float(y0)), size=cfg.size, cell_size=cfg.cell_size)
        if data["S"].shape[0] != latent_dim:
            raise MapConfigError(f"saved S {tuple(data['S'].shape)} does not hold D={latent_dim} latents")
        return cls(grid, cfg, weight, pe, data["S"], data["N"])


def save_map(path: Path | str, gmap: GlobalMap) -> None:
    """Write ``gmap`` atomically as :func:`load_map` reads it (``torch.save(gmap.to_dict())``)."""
    buf = io.BytesIO()
    torch.save(gmap.to_dict(), buf)
    atomic_write_bytes(path, buf.getvalue())


def load_map(path: Path | str, cfg: MapConfig, latent_dim: int, *, weight: bool, pe: bool) -> GlobalMap:
    """A map file written with ``torch.save(gmap.to_dict())``, read with ``weights_only=True``.

    A missing, unreadable or foreign file is a DataError naming it; a map of another configuration
    a :class:`MapConfigError` naming the file and every differing key."""
    path = Path(path)
    data = read_tensor_file(path, "map", "build_maps")
    missing = [k for k in ("format_version", "origin_xy", "S", "N") if not isinstance(data, dict) or k not in data]
    if missing:
        raise DataError(f"{path}: not a map of this project (no {', '.join(missing)})")
    try:
        return GlobalMap.from_dict(data, cfg, latent_dim, weight=weight, pe=pe)
    except MapConfigError as err:
        raise MapConfigError(f"{path}: {err}") from None
