"""Renderer-design stage ``map_colour``: how much colour the trained models' *maps* hold at the true surface, read
out linearly, against what their fields draw there (docs/studies/recon-diagnostics.md, section 10).

For each probed (design, variant): the maps of the first ``train_scenes`` training scenes and of every test scene are
built from their map frames, as Table I builds them. At up to ``PIXELS_PER_FRAME`` registered pixels of every
``stride``-th frame the latents are read at the pixel's true point (the sensor's depth back-projected):

* ``pixel``: the pixel's own latent from the encoder (the frame encoded as if registered);
* ``cell``: the latent of the map cell that contains the point (M = S / N, eqs. 6-7);
* ``lookup``: the latent the design's renderer looks up there (bilinear, normalised or nearest);
* ``cell_uniform`` (weighted variants only): the cell's latent in a map built from the same latents with every weight
  logit 0, so beta is uniform over each frame's registered pixels (what the weighted map's weights cost; section 11).

A ridge read-out from each to the pixel's colour is fitted on the training scenes and scored on the test scenes, with
one block of weights (``1 band``) or one per height band of eight (``8 bands``, the band table's bands); the pixels'
own read-out is also applied to the cell latents (a linear read-out commutes with eq. 7's weighted mean). Beside them,
on the same test pixels: each frame's mean colour, the design's field at the true point (``renderer.colour_at``)
and the per-(cell, band) colour tables of the map frames (studies/recon_diagnostics/band_colours.py: exact colours,
no encoder). Scores are the mean over frames of each frame's PSNR on its sampled pixels whose (cell, 8-band) the
table holds."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import torch
from torch import Tensor, nn

from rnr.config import Config, ConfigError
from rnr.data.store import SceneFrames, load_split
from rnr.errors import DataError
from rnr.evaluation.recon import build_scene_map
from rnr.inference.fast_encoder import with_inference_precision
from rnr.io.atomic import atomic_write_json
from rnr.mapping.fusion import GlobalMap
from rnr.mapping.registration import backproject_frames, register_frames
from rnr.model import RNRMapModel, Variant, frames_to_tensors, load_model
from rnr.rendering.lookup import lookup_latents_nearest
from studies.common import paths, run_study_stage, study_file, variant_arg
from studies.recon_diagnostics.band_colours import band_table, height_band
from studies.renderer_design.design import STUDY, design_config, designs

BANDS = 8
"""Height bands of the banded read-out and of the finer colour table (section 1's 8 bands)."""
PIXELS_PER_FRAME = 1500
RIDGE = 1e-6
"""Ridge of the read-out fits, times the number of pixels (the latents' per-dimension variance is about 1 / D)."""
SOURCES = ("pixel", "cell", "lookup", "cell_uniform")


class UniformWeights(nn.Module):
    """``encoder``'s latents with every weight logit 0 (beta uniform over a frame's registered pixels, eq. 6); the
    encoder's own output when it has no weights."""

    def __init__(self, encoder: nn.Module):
        super().__init__()
        self.encoder = encoder
        self.weight, self.pe, self.pe_bands = encoder.weight, encoder.pe, encoder.pe_bands
        self.logit_bound = encoder.logit_bound

    def forward(self, rgb: Tensor, depth_m: Tensor, position: Tensor | None = None) -> tuple[Tensor, Tensor | None]:
        latents, logits = self.encoder(rgb, depth_m, position)
        return latents, None if logits is None else torch.zeros_like(logits)


@torch.no_grad()
def uniform_weight_map(model: RNRMapModel, scene: SceneFrames, cfg: Config) -> GlobalMap:
    """``build_scene_map`` of ``scene`` with ``model``'s encoder behind :class:`UniformWeights` (beta uniform)."""
    gmap, _ = build_scene_map(SimpleNamespace(encoder=UniformWeights(model.encoder), variant=model.variant), scene,
                              cfg)
    return gmap


@torch.no_grad()
def surface_samples(model: RNRMapModel, gmap: GlobalMap, scene: SceneFrames, cfg: Config, stride: int,
                    seed: int, uniform: GlobalMap | None = None) -> dict[str, torch.Tensor]:
    """Up to ``PIXELS_PER_FRAME`` registered pixels (drawn with ``seed``) of every ``stride``-th frame: ``pixel``,
    ``cell`` [N, D] and ``lookup`` [N, D'] latents, ``band`` [N] (of ``BANDS``), ``colour`` [N, 3], ``field`` [N, 3]
    (the field's colour at the true point), ``table1`` / ``table8`` [N, 3] (the map frames' colour per cell / per
    (cell, band)), ``held`` [N] (the 8-band table holds the pixel's (cell, band)) and ``frame`` [N]; with a
    ``uniform`` map (:func:`uniform_weight_map`) also its ``cell_uniform`` latents [N, D]."""
    mc, grid = cfg.model.map, gmap.grid
    tables = {bands: band_table(scene, scene.map_frames, grid, mc, bands) for bands in (1, BANDS)}
    K = torch.from_numpy(scene.K.astype(np.float32))
    latents, origin = gmap.latents(), torch.as_tensor(grid.origin_xy, dtype=torch.float32)
    rows: dict[str, list[torch.Tensor]] = {}
    gen = torch.Generator().manual_seed(seed)
    for i in range(0, len(scene), stride):
        rgb, depth, pose = frames_to_tensors(scene, np.array([i]))
        local = register_frames(model.encoder, rgb, depth, K, pose, grid, mc)  # the latents, mask and cells
        idx = torch.nonzero(local.mask.reshape(-1))[:, 0]
        if len(idx) == 0:
            continue
        idx = idx[torch.randperm(len(idx), generator=gen)[:PIXELS_PER_FRAME]]
        pts = backproject_frames(depth, K, pose).reshape(-1, 3)[idx]
        band = height_band(pts[:, 2], mc, BANDS)
        cell = local.cells.reshape(-1)[idx]
        found = {"pixel": local.latents[0].reshape(local.latents.shape[1], -1).T[idx],
                 "cell": lookup_latents_nearest(latents, origin, grid.cell_size, pts[:, :2]),
                 "lookup": model.renderer.field_latent(latents, origin, grid.cell_size, pts[:, :2]),
                 "band": band, "colour": rgb.permute(0, 2, 3, 1).reshape(-1, 3)[idx],
                 "field": model.renderer.colour_at(latents, grid.origin_xy, grid.cell_size, pts).clamp(0, 1),
                 "table1": tables[1].mean[cell], "table8": tables[BANDS].mean[cell * BANDS + band],
                 "held": tables[BANDS].count[cell * BANDS + band] > 0, "frame": torch.full((len(idx),), i)}
        if uniform is not None:
            found["cell_uniform"] = lookup_latents_nearest(uniform.latents(), origin, grid.cell_size, pts[:, :2])
        for key, value in found.items():
            rows.setdefault(key, []).append(value)
    if not rows:
        raise DataError(f"scene {scene.name}: no registered pixel in any {stride}-th frame")
    return {key: torch.cat(value) for key, value in rows.items()}


def design_matrix(latent: torch.Tensor, band: torch.Tensor, bands: int) -> torch.Tensor:
    """``latent`` [N, D], ``band`` [N] -> [N, bands (D + 1)] float64: [latent, 1] in the pixel's band's block (all
    pixels in one block for ``bands`` 1)."""
    x = torch.cat([latent, torch.ones(len(latent), 1, dtype=latent.dtype)], dim=1).double()
    out = torch.zeros(len(x), bands, x.shape[1], dtype=torch.float64)
    out[torch.arange(len(x)), band if bands > 1 else torch.zeros_like(band)] = x
    return out.reshape(len(x), -1)


def fit_readout(x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """Ridge regression of ``y`` [N, 3] on ``x`` [N, F] (``RIDGE`` x N on the diagonal): weights [F, 3]."""
    gram = x.T @ x + RIDGE * len(x) * torch.eye(x.shape[1], dtype=x.dtype)
    return torch.linalg.solve(gram, x.T @ y.double())


def frame_psnr(pred: torch.Tensor, target: torch.Tensor, frame: torch.Tensor) -> float:
    """The mean over frames of each frame's PSNR (dB) of ``pred`` against ``target`` [N, 3] (in [0, 1], ``pred``
    clamped) on its pixels; ``frame`` [N] says which pixel is whose."""
    out = []
    for f in torch.unique(frame):
        sel = frame == f
        mse = ((pred[sel].float().clamp(0, 1) - target[sel]) ** 2).mean().clamp_min(1e-10)
        out.append(float(-10.0 * torch.log10(mse)))
    return float(np.mean(out))


def frame_mean_colour(colour: torch.Tensor, frame: torch.Tensor) -> torch.Tensor:
    """Each pixel painted with its frame's mean colour over the frame's sampled pixels: [N, 3]."""
    out = torch.empty_like(colour)
    for f in torch.unique(frame):
        sel = frame == f
        out[sel] = colour[sel].mean(0)
    return out


def readouts(train: dict[str, torch.Tensor], test: dict[str, torch.Tensor]) -> dict[str, float]:
    """Every score of one model from its training- and test-scene samples (:func:`surface_samples`, concatenated,
    frames numbered apart): the test pixels the 8-band table holds only."""
    test = {k: v[test["held"]] for k, v in test.items()}
    target, frame = test["colour"], test["frame"]
    out = {"pixels": int(len(target)), "mean_colour": frame_psnr(frame_mean_colour(target, frame), target, frame),
           "field": frame_psnr(test["field"], target, frame), "table1": frame_psnr(test["table1"], target, frame),
           f"table{BANDS}": frame_psnr(test[f"table{BANDS}"], target, frame)}
    for bands in (1, BANDS):
        for source in (s for s in SOURCES if s in test):
            w = fit_readout(design_matrix(train[source], train["band"], bands), train["colour"])
            out[f"{source}_{bands}"] = frame_psnr(design_matrix(test[source], test["band"], bands) @ w, target, frame)
            if source == "pixel":  # the pixels' read-out on the map's cell latents
                out[f"pixel_on_cell_{bands}"] = frame_psnr(design_matrix(test["cell"], test["band"], bands) @ w,
                                                           target, frame)
    return out


def split_samples(cfg: Config, model: RNRMapModel, scenes: list[SceneFrames], stride: int) -> dict[str, torch.Tensor]:
    """:func:`surface_samples` of every scene's map (scene k drawn with seed k), concatenated, frames numbered apart."""
    parts, offset = [], 0
    for k, scene in enumerate(scenes):
        gmap, _ = build_scene_map(model, scene, cfg)
        uniform = uniform_weight_map(model, scene, cfg) if model.variant.weight else None
        part = surface_samples(model, gmap, scene, cfg, stride, seed=k, uniform=uniform)
        part["frame"] = part["frame"] + offset
        offset += len(scene)
        parts.append(part)
    return {key: torch.cat([p[key] for p in parts]) for key in parts[0]}


def probe(cfg: Config, model: RNRMapModel, train: list[SceneFrames], test: list[SceneFrames],
          stride: int) -> dict[str, float]:
    """:func:`readouts` of ``model`` (built for ``cfg``) on ``train`` and ``test`` scenes."""
    return readouts(split_samples(cfg, model, train, stride), split_samples(cfg, model, test, stride))


def probe_settings(study: str = STUDY) -> tuple[list[str], int, int]:
    """``map_colour`` of the study's params: (designs probed, training scenes that fit the read-outs, frame stride);
    a ConfigError if it is malformed or names a design the study does not compare."""
    own = study_file(study).get("map_colour")
    if not isinstance(own, dict) or not isinstance(own.get("designs"), list) or not own["designs"]:
        raise ConfigError(f"studies/{study}/params.yaml: map_colour must hold a non-empty list designs "
                          "(and train_scenes, stride)")
    unknown = [d for d in own["designs"] if d not in designs(study)]
    if unknown:
        raise ConfigError(f"studies/{study}/params.yaml: map_colour.designs {unknown} are not compared")
    return [str(d) for d in own["designs"]], int(own.get("train_scenes", 6)), int(own.get("stride", 10))


def main(params: Config, design: str, variant: Variant, resized: Path, model: Path, metrics: Path) -> str:
    """The probe of one trained model (``map_colour@<design>-<variant>``)."""
    _, n_train, stride = probe_settings()
    cfg = design_config(params, design, STUDY)
    net = with_inference_precision(load_model(model, cfg.model, variant), cfg.inference)
    net.eval()
    train = list(load_split(resized, "train"))[:n_train]
    test = list(load_split(resized, "test"))
    result = probe(cfg, net, train, test, stride)
    atomic_write_json(metrics, {"design": design, "variant": variant.tag, "stride": stride, "train_scenes": n_train,
                                "bands": BANDS, **result})
    over = {k: result[k] - result["mean_colour"] for k in ("pixel_1", "cell_1", "field", "table1")}
    return (f"{variant.label}, design {design}: over the mean colour at the true points, pixels' latents "
            f"{over['pixel_1']:+.2f} dB, the map's cells {over['cell_1']:+.2f} dB, the field {over['field']:+.2f} dB, "
            f"the colour table {over['table1']:+.2f} dB")


if __name__ == "__main__":
    run_study_stage("studies.renderer_design.map_colour", main, __doc__,
                    (("design", {"type": str, "help": "a name of the study's designs"}),
                     ("variant", {"type": variant_arg, "help": "a variant tag, e.g. true_true"}),
                     *paths("resized", "model", "metrics")))
