"""Autoencoder training on a tiny generated scene: resumable, deterministic, and it learns."""

import dataclasses

import numpy as np
import pytest
import torch

from rnr.config import ConfigError, from_dict
from rnr.data.store import SceneFrames
from rnr.errors import DataError
from rnr.mapping import height_r2
from rnr.mapping.colour_probe import colour_r2, colour_share
from rnr.model import RNRMapModel, Variant, frames_to_tensors, load_model, save_model
from rnr.rendering import lookup_latents, surface_points
from rnr.training.autoencoder import (
    COLOUR_RIDGE,
    ClipPieces,
    draw_clip,
    free_space_opacity,
    logit_l2_penalty,
    parameter_groups,
    sample_clip,
    train_autoencoder,
    training_step,
)
from rnr.training.schedule import warmup_cosine
from tests.conftest import tiny_room

TINY = {
    "model": {"map": {"size": 48}, "encoder": {"width": 8, "latent_dim": 8, "pe_bands": 2},
              "renderer": {"layers": 2, "width": 16, "pe_bands": 2, "samples": 8}},
    "train_autoencoder": {"steps": 8, "rays": 64, "clip_frames": 4, "clip_stride": 1, "checkpoint_every": 3},
}


@pytest.fixture(scope="module")
def tiny_scene() -> SceneFrames:
    """Twelve noise-free frames of a generated room at 40 x 30 pixels, f = 32."""
    return tiny_room(12, 0.25)


def test_clips_have_context_and_unseen_frames():
    cfg = from_dict(TINY).train_autoencoder
    rng = np.random.default_rng(0)
    for n in (4, 12, 200):
        context, unseen = sample_clip(n, cfg, rng)
        assert len(context) == 2 and len(unseen) == 2
        assert not set(context) & set(unseen) and max(np.max(context), np.max(unseen)) < n


def test_killed_run_resumes_to_the_same_result(tiny_scene, tmp_path):
    cfg = from_dict(TINY)
    variant = Variant(weight=True, pe=True)
    full = train_autoencoder(cfg, variant, [tiny_scene], tmp_path / "a.pt", tmp_path / "a.ckpt")
    # the same run "killed" after 4 steps (last checkpoint at step 3), then started again
    train_autoencoder(cfg, variant, [tiny_scene], tmp_path / "b.pt", tmp_path / "b.ckpt", stop_after=4)
    assert not (tmp_path / "b.pt").exists()  # no final model from an unfinished run
    resumed = train_autoencoder(cfg, variant, [tiny_scene], tmp_path / "b.pt", tmp_path / "b.ckpt")
    assert [h["loss"] for h in resumed["history"]] == [h["loss"] for h in full["history"]]
    a = torch.load(tmp_path / "a.pt", weights_only=True)["state"]
    b = torch.load(tmp_path / "b.pt", weights_only=True)["state"]
    assert all(torch.equal(a[k], b[k]) for k in a)


def test_checkpoint_of_another_configuration_is_not_resumed(tiny_scene, tmp_path, capsys):
    cfg = from_dict(TINY)
    variant = Variant(weight=False, pe=False)
    train_autoencoder(cfg, variant, [tiny_scene], tmp_path / "m.pt", tmp_path / "m.ckpt", stop_after=3)
    other = dataclasses.replace(cfg, train_autoencoder=dataclasses.replace(cfg.train_autoencoder, lr=5e-4))
    result = train_autoencoder(other, variant, [tiny_scene], tmp_path / "m.pt", tmp_path / "m.ckpt")
    assert "starting afresh" in capsys.readouterr().out
    assert result["steps"] == other.train_autoencoder.steps


def test_checkpoint_saved_before_a_key_existed_resumes_as_that_keys_default(tiny_scene, tmp_path, capsys):
    """A checkpoint whose saved configuration lacks a later key (``encoder.pe_init``,
    ``train.logit_l2``) was made with the key's default: training resumes from it, to the same result
    as the uninterrupted run; a saved key this version does not know makes it start afresh, naming it."""
    cfg = from_dict(TINY)
    variant = Variant(weight=True, pe=True)
    full = train_autoencoder(cfg, variant, [tiny_scene], tmp_path / "a.pt", tmp_path / "a.ckpt")
    train_autoencoder(cfg, variant, [tiny_scene], tmp_path / "b.pt", tmp_path / "b.ckpt", stop_after=4)
    blob = torch.load(tmp_path / "b.ckpt", weights_only=True)
    assert 0 < blob["step"] < cfg.train_autoencoder.steps
    del blob["config"]["model"]["encoder"]["pe_init"], blob["config"]["train"]["logit_l2"]
    torch.save(blob, tmp_path / "b.ckpt")
    capsys.readouterr()
    resumed = train_autoencoder(cfg, variant, [tiny_scene], tmp_path / "b.pt", tmp_path / "b.ckpt")
    assert f"resuming from step {blob['step']}" in capsys.readouterr().out
    assert resumed["history"] == full["history"]
    blob["config"]["model"]["encoder"]["pe_sparkle"] = 1
    torch.save(blob, tmp_path / "c.ckpt")
    train_autoencoder(cfg, variant, [tiny_scene], tmp_path / "c.pt", tmp_path / "c.ckpt", stop_after=1)
    assert "starting afresh" in (out := capsys.readouterr().out) and "model.encoder.pe_sparkle" in out


def test_model_file_refuses_another_variant_or_configuration(tiny_scene, tmp_path):
    cfg = from_dict(TINY)
    train_autoencoder(cfg, Variant(True, False), [tiny_scene], tmp_path / "m.pt", tmp_path / "m.ckpt")
    load_model(tmp_path / "m.pt", cfg.model, Variant(True, False))
    with pytest.raises(DataError, match="variant true_false, expected false_false"):
        load_model(tmp_path / "m.pt", cfg.model, Variant(False, False))
    bigger = dataclasses.replace(cfg.model, encoder=dataclasses.replace(cfg.model.encoder, width=16))
    with pytest.raises(DataError, match=r"\(model\.encoder\.width\)"):
        load_model(tmp_path / "m.pt", bigger, Variant(True, False))


def test_model_saved_before_a_key_existed_loads_as_that_keys_default(tmp_path):
    """A model file whose configuration lacks a later key (``encoder.pe_init``) was made with its
    default: it loads under the default and is refused, naming the key, under another value; a key this
    version does not know is refused too."""
    cfg = from_dict(TINY)
    variant = Variant(False, True)
    save_model(tmp_path / "m.pt", RNRMapModel(cfg.model, variant), variant, cfg.model)
    blob = torch.load(tmp_path / "m.pt", weights_only=True)
    del blob["model"]["encoder"]["pe_init"]
    torch.save(blob, tmp_path / "old.pt")
    load_model(tmp_path / "old.pt", cfg.model, variant)
    zero = dataclasses.replace(cfg.model, encoder=dataclasses.replace(cfg.model.encoder, pe_init="zero"))
    with pytest.raises(DataError, match=r"old\.pt: made with .* \(model\.encoder\.pe_init\)"):
        load_model(tmp_path / "old.pt", zero, variant)
    blob["model"]["encoder"]["pe_sparkle"] = 1
    torch.save(blob, tmp_path / "new.pt")
    with pytest.raises(DataError, match=r"new\.pt: .*cannot read .*model\.encoder\.pe_sparkle"):
        load_model(tmp_path / "new.pt", cfg.model, variant)


def test_training_reduces_the_loss(tiny_scene, tmp_path):
    cfg = from_dict({**TINY, "train_autoencoder": {**TINY["train_autoencoder"], "steps": 60, "rays": 128,
                                                    "checkpoint_every": 60, "lr": 3e-3}})
    result = train_autoencoder(cfg, Variant(True, True), [tiny_scene], tmp_path / "m.pt", tmp_path / "m.ckpt")
    losses = [h["loss"] for h in result["history"]]
    assert np.mean(losses[-10:]) < 0.8 * np.mean(losses[:10])


def test_the_logit_head_has_its_own_learning_rate_and_the_history_its_spread(tiny_scene, tmp_path):
    cfg = from_dict({**TINY, "train_autoencoder": {**TINY["train_autoencoder"], "logit_lr_scale": 0.1}})
    model = RNRMapModel(cfg.model, Variant(True, True))
    groups = parameter_groups(model, cfg.train_autoencoder)
    head = [id(p) for p in model.encoder.logit_head.parameters()]
    assert [id(p) for p in groups[1]["params"]] == head
    assert groups[1]["lr"] == pytest.approx(0.1 * cfg.train_autoencoder.lr) and "lr" not in groups[0]
    assert sorted(id(p) for g in groups for p in g["params"]) == sorted(id(p) for p in model.parameters())
    assert len(parameter_groups(RNRMapModel(cfg.model, Variant(False, True)), cfg.train_autoencoder)) == 1
    result = train_autoencoder(cfg, Variant(True, False), [tiny_scene], tmp_path / "m.pt", tmp_path / "m.ckpt")
    assert all(h["logit_std"] >= 0 and 0 <= h["logit_saturated"] <= 1 for h in result["history"])
    assert result["history"][0]["logit_std"] == 0.0  # the head starts at zero: beta uniform
    assert result["history"][-1]["logit_std"] > 0.0 and "logit_std" in result
    plain = train_autoencoder(cfg, Variant(False, False), [tiny_scene], tmp_path / "p.pt", tmp_path / "p.ckpt")
    assert "logit_std" not in plain["history"][0] and "logit_std" not in plain


def test_logit_l2_penalty_is_the_mean_square_over_the_registered_pixels():
    logits = torch.tensor([[[1.0, -2.0], [3.0, 4.0]]])
    mask = torch.tensor([[[True, True], [False, True]]])
    assert float(logit_l2_penalty(logits, mask)) == pytest.approx((1 + 4 + 16) / 3)
    assert float(logit_l2_penalty(logits, torch.zeros_like(mask))) == 0.0


@pytest.mark.parametrize("clips", [1, 2])
def test_a_step_with_logit_l2_adds_the_penalty_of_each_clip_once(tiny_scene, clips):
    """The step's loss grows by logit_l2 x the clips' mean penalty over their context frames."""
    def config(l2):
        return from_dict({**TINY, "train_autoencoder": {**TINY["train_autoencoder"], "logit_l2": l2,
                                                        "clips_per_step": clips, "colour_retention": 0.0}})
    model = RNRMapModel(config(0).model, Variant(True, True))
    with torch.no_grad():  # a trained-looking head (it starts at zero, where the penalty is 0)
        model.encoder.logit_head.weight.normal_(0, 0.5, generator=torch.Generator().manual_seed(3))
    plain, _ = training_step(model, [tiny_scene], config(0.0).train_autoencoder, 0, 5)
    penalised, stats = training_step(model, [tiny_scene], config(0.5).train_autoencoder, 0, 5)
    expected = []
    for c in range(clips):
        draw = draw_clip([tiny_scene], config(0.5).train_autoencoder, model.cfg, 0, 5, c)
        rgb, depth, poses = frames_to_tensors(draw.scene, draw.context)
        K = torch.from_numpy(draw.scene.K.astype(np.float32))
        with torch.no_grad():
            local = model.build_map(rgb, depth, K, poses, draw.grid)[2]
        expected.append(float(logit_l2_penalty(local.logits, local.mask)))
    assert min(expected) > 0
    assert float((penalised - plain).detach()) == pytest.approx(0.5 * np.mean(expected), rel=1e-4)
    assert stats["loss"] == pytest.approx(float(plain.detach()), rel=1e-5)  # the statistics: reconstruction only


def test_a_step_with_height_decorrelation_adds_its_weight_times_the_height_r2(tiny_scene):
    """The step's loss grows by height_decorrelation x the clip's within-cell height_r2 over its context
    frames, which the step also reports with the pooled one (for any variant, without the penalty too)."""
    def config(w):
        return from_dict({**TINY, "train_autoencoder": {**TINY["train_autoencoder"], "height_decorrelation": w,
                                                        "colour_retention": 0.0}})
    model = RNRMapModel(config(0).model, Variant(False, True))
    pieces = ClipPieces(model)
    plain, _ = training_step(model, [tiny_scene], config(0.0).train_autoencoder, 0, 5, forward=pieces)
    r2, r2_cell = pieces.diagnostics["height_r2"], pieces.diagnostics["height_r2_cell"]
    penalised, stats = training_step(model, [tiny_scene], config(0.5).train_autoencoder, 0, 5)
    draw = draw_clip([tiny_scene], config(0.5).train_autoencoder, model.cfg, 0, 5, 0)
    rgb, depth, poses = frames_to_tensors(draw.scene, draw.context)
    with torch.no_grad():
        local = model.build_map(rgb, depth, torch.from_numpy(draw.scene.K.astype(np.float32)), poses, draw.grid)[2]
    bands = model.encoder.pe_bands
    pooled = float(height_r2(local.latents, local.heights, local.mask, bands))
    expected = float(height_r2(local.latents, local.heights, local.mask, bands, local.cells))
    assert 0 < expected < 1 and r2_cell == pytest.approx(expected, rel=1e-9) and r2 == pytest.approx(pooled, rel=1e-9)
    # the colour probe of the same context frames, logged beside the height share
    assert pieces.diagnostics["colour_r2"] == pytest.approx(colour_r2(local.latents, rgb, local.mask), rel=1e-9)
    assert pieces.diagnostics["colour_r2_cell"] == pytest.approx(
        colour_r2(local.latents, rgb, local.mask, local.cells), rel=1e-9)
    assert float((penalised - plain).detach()) == pytest.approx(0.5 * expected, rel=1e-4)
    assert stats["loss"] == pytest.approx(float(plain.detach()), rel=1e-5)  # the statistics: reconstruction only


def test_a_step_with_colour_retention_adds_its_weight_times_the_colour_left_unexplained(tiny_scene):
    """The step's loss grows by colour_retention x (1 - the ridge colour share of the context pixels)."""
    def config(w):
        return from_dict({**TINY, "train_autoencoder": {**TINY["train_autoencoder"], "colour_retention": w}})
    model = RNRMapModel(config(0).model, Variant(True, True))
    plain, _ = training_step(model, [tiny_scene], config(0.0).train_autoencoder, 0, 5)
    penalised, stats = training_step(model, [tiny_scene], config(0.5).train_autoencoder, 0, 5)
    draw = draw_clip([tiny_scene], config(0.5).train_autoencoder, model.cfg, 0, 5, 0)
    rgb, depth, poses = frames_to_tensors(draw.scene, draw.context)
    with torch.no_grad():
        local = model.build_map(rgb, depth, torch.from_numpy(draw.scene.K.astype(np.float32)), poses, draw.grid)[2]
        kept = float(colour_share(local.latents, rgb, local.mask, ridge=COLOUR_RIDGE))
    assert 0 < kept < 1
    assert float((penalised - plain).detach()) == pytest.approx(0.5 * (1 - kept), rel=1e-4)
    assert stats["loss"] == pytest.approx(float(plain.detach()), rel=1e-5)  # the statistics: reconstruction only


def test_colour_retention_at_the_cell_level_fits_the_cells_mean_latents_to_their_mean_colours(tiny_scene):
    """colour_retention_level = cell: the penalty is the weight x (1 - the ridge colour share of the clip map's cells),
    another figure than the pixels' one."""
    def config(w, level):
        return from_dict({**TINY, "train_autoencoder": {**TINY["train_autoencoder"], "colour_retention": w,
                                                        "colour_retention_level": level}})
    model = RNRMapModel(config(0, "cell").model, Variant(True, True))
    plain, _ = training_step(model, [tiny_scene], config(0.0, "cell").train_autoencoder, 0, 5)
    penalised, _ = training_step(model, [tiny_scene], config(0.5, "cell").train_autoencoder, 0, 5)
    draw = draw_clip([tiny_scene], config(0.5, "cell").train_autoencoder, model.cfg, 0, 5, 0)
    rgb, depth, poses = frames_to_tensors(draw.scene, draw.context)
    with torch.no_grad():
        local = model.build_map(rgb, depth, torch.from_numpy(draw.scene.K.astype(np.float32)), poses, draw.grid)[2]
        cells = float(colour_share(local.latents, rgb, local.mask, local.cells, ridge=COLOUR_RIDGE))
        pixels = float(colour_share(local.latents, rgb, local.mask, ridge=COLOUR_RIDGE))
    assert 0 < cells < 1 and abs(cells - pixels) > 1e-3
    assert float((penalised - plain).detach()) == pytest.approx(0.5 * (1 - cells), rel=1e-4)
    with pytest.raises(ConfigError, match="colour_retention_level"):
        config(0.5, "map")


def _short_run_tail(scene, tmp_path, key: str, value: float, diagnostic: str) -> float:
    """Mean ``diagnostic`` over the last 5 of 30 RNR-Map++ training steps with ``train_autoencoder.<key>`` = value."""
    cfg = from_dict({**TINY, "train_autoencoder": {**TINY["train_autoencoder"], "steps": 30, "lr": 3e-3,
                                                    "checkpoint_every": 30, "diagnostics": True, key: value}})
    name = f"{key}_{value}"
    result = train_autoencoder(cfg, Variant(True, True), [scene], tmp_path / f"{name}.pt", tmp_path / f"{name}.ckpt")
    return float(np.mean([h[diagnostic] for h in result["history"][-5:]]))


def test_colour_retention_keeps_more_colour_in_the_latents(tiny_scene, tmp_path):
    free, kept = (_short_run_tail(tiny_scene, tmp_path, "colour_retention", w, "colour_r2") for w in (0.0, 1.0))
    print(f"colour R², last 5 steps: free {free:.3f}, with colour_retention {kept:.3f}")
    assert kept > free + 0.05 and kept > 0.5


def test_the_latent_diagnostics_cost_nothing_when_off_and_leave_the_model_unchanged(tiny_scene, tmp_path):
    """``train_autoencoder.diagnostics`` only measures: the same run with and without it ends in the same weights,
    and without it the history has no height or colour R²."""
    runs = {}
    for on in (False, True):
        cfg = from_dict({**TINY, "train_autoencoder": {**TINY["train_autoencoder"], "steps": 4, "diagnostics": on}})
        out = train_autoencoder(cfg, Variant(True, True), [tiny_scene], tmp_path / f"{on}.pt", tmp_path / f"{on}.ckpt")
        runs[on] = (out, torch.load(tmp_path / f"{on}.pt", weights_only=True)["state"])
    (off, off_state), (on, on_state) = runs[False], runs[True]
    assert all(torch.equal(off_state[k], on_state[k]) for k in off_state)
    assert [h["loss"] for h in off["history"]] == [h["loss"] for h in on["history"]]
    assert "colour_r2" in on["history"][-1] and "height_r2_cell" in on
    assert not {"colour_r2", "height_r2", "height_r2_cell", "colour_r2_cell"} & (set(off["history"][-1]) | set(off))


def test_logit_l2_holds_the_head_nearer_uniform(tiny_scene, tmp_path):
    free, held = (_short_run_tail(tiny_scene, tmp_path, "logit_l2", l2, "logit_std") for l2 in (0.0, 1.0))
    print(f"logit std, last 5 steps: free {free:.4f}, held {held:.4f}")
    assert free > 0 and held < 0.5 * free


def test_a_decaying_schedule_sets_each_groups_lr_and_resumes_to_the_same_result(tiny_scene, tmp_path):
    """warmup_steps / lr_final_ratio scale every parameter group's lr (the weight head's keeps its
    logit_lr_scale) by warmup_cosine of the step, and a killed run resumes onto the same schedule."""
    cfg = from_dict({**TINY, "train_autoencoder": {**TINY["train_autoencoder"], "warmup_steps": 2,
                                                    "lr_final_ratio": 0.1, "logit_lr_scale": 0.5}})
    variant = Variant(weight=True, pe=False)
    full = train_autoencoder(cfg, variant, [tiny_scene], tmp_path / "a.pt", tmp_path / "a.ckpt")
    blob = torch.load(tmp_path / "a.ckpt", weights_only=True)
    last = warmup_cosine(cfg.train_autoencoder.steps - 1, cfg.train_autoencoder.steps, 2, 0.1)
    lrs = [g["lr"] for g in blob["optimizer"]["param_groups"]]
    assert lrs == pytest.approx([1e-3 * last, 0.5e-3 * last]) and last == pytest.approx(0.1)
    train_autoencoder(cfg, variant, [tiny_scene], tmp_path / "b.pt", tmp_path / "b.ckpt", stop_after=4)
    resumed = train_autoencoder(cfg, variant, [tiny_scene], tmp_path / "b.pt", tmp_path / "b.ckpt")
    assert resumed["history"] == full["history"]
    constant = train_autoencoder(from_dict(TINY), variant, [tiny_scene], tmp_path / "c.pt", tmp_path / "c.ckpt")
    assert constant["history"] != full["history"]


def test_a_step_with_surface_colour_weight_adds_the_fields_l1_at_the_sensor_surface(tiny_scene):
    """The step's loss grows by surface_colour_weight x the mean L1 of the field's colour at every ray's
    back-projected sensor depth against its pixel, computed here from the map and the field directly."""
    def config(w):
        return from_dict({**TINY, "train_autoencoder": {**TINY["train_autoencoder"], "surface_colour_weight": w,
                                                        "colour_retention": 0.0}})
    model = RNRMapModel(config(0).model, Variant(True, True))
    plain, _ = training_step(model, [tiny_scene], config(0.0).train_autoencoder, 0, 5)
    penalised, stats = training_step(model, [tiny_scene], config(0.5).train_autoencoder, 0, 5)
    draw = draw_clip([tiny_scene], config(0.5).train_autoencoder, model.cfg, 0, 5, 0)
    rgb, depth, poses = frames_to_tensors(draw.scene, draw.context)
    rays = draw.rays
    valid = rays["depth"] > 0
    assert valid.float().mean() > 0.5
    with torch.no_grad():
        M = model.build_map(rgb, depth, torch.from_numpy(draw.scene.K.astype(np.float32)), poses, draw.grid)[0]
        point = rays["origins"] + rays["dirs"] * (rays["depth"] / rays["z_scale"])[:, None]
        origin = torch.tensor(draw.grid.origin_xy, dtype=torch.float32)
        latent = lookup_latents(M, origin, draw.grid.cell_size, point[:, :2])
        _, colour = model.renderer.field(latent, (point[:, :2] - origin) / draw.grid.cell_size, point[:, 2])
        expected = float((colour - rays["rgb"]).abs().mean(dim=1)[valid].mean())
    assert expected > 0.01
    assert float((penalised - plain).detach()) == pytest.approx(0.5 * expected, rel=1e-4)
    assert stats["loss"] == pytest.approx(float(plain.detach()), rel=1e-5)  # the statistics: reconstruction only


def _clip_map(model: RNRMapModel, draw) -> torch.Tensor:
    """The map [D, U, V] that ``model`` builds from ``draw``'s context frames (no grad)."""
    rgb, depth, poses = frames_to_tensors(draw.scene, draw.context)
    with torch.no_grad():
        return model.build_map(rgb, depth, torch.from_numpy(draw.scene.K.astype(np.float32)), poses, draw.grid)[0]


def _unseen_clip_maps(scene, tmp_path, changes: dict, tag: str):
    """Train RNR-Map++ 30 steps on ``scene`` with ``changes`` to train_autoencoder, then yield (model, draw, map) for
    four clips the run never drew."""
    cfg = from_dict({**TINY, "train_autoencoder": {**TINY["train_autoencoder"], "steps": 30, "lr": 3e-3,
                                                    "checkpoint_every": 30, **changes}})
    train_autoencoder(cfg, Variant(True, True), [scene], tmp_path / f"{tag}.pt", tmp_path / f"{tag}.ckpt")
    model = load_model(tmp_path / f"{tag}.pt", cfg.model, Variant(True, True))
    for step in range(40, 44):
        draw = draw_clip([scene], cfg.train_autoencoder, model.cfg, 1, step, 0)
        yield model, draw, _clip_map(model, draw)


def test_surface_colour_weight_trains_the_field_colour_at_the_surface(tiny_scene, tmp_path):
    """30 steps: with the surface term the field's colour at the sensor's surface points ends closer to the pixels."""
    def surface_error(weight: float) -> float:
        errors = []
        for model, draw, M in _unseen_clip_maps(tiny_scene, tmp_path, {"surface_colour_weight": weight}, f"s{weight}"):
            r = draw.rays
            valid = r["depth"] > 0
            point = surface_points(r["origins"][valid], r["dirs"][valid], r["z_scale"][valid], r["depth"][valid])
            with torch.no_grad():
                colour = model.renderer.colour_at(M, draw.grid.origin_xy, draw.grid.cell_size, point)
            errors.append(float((colour - r["rgb"][valid]).abs().mean()))
        return float(np.mean(errors))
    plain, supervised = surface_error(0.0), surface_error(1.0)
    print(f"field colour L1 at the surface after 30 steps: plain {plain:.4f}, surface term {supervised:.4f}")
    assert supervised < 0.8 * plain


def test_free_space_opacity_counts_the_weight_in_front_of_the_sensor_surface_only():
    """Rays of sensor distance 2 m (z-depth 1.6 m at z_scale 0.8), margin 0.1 m: the weight of samples closer than
    1.9 m counts, the weight at or behind it and every ray without depth do not; the sum is over n_valid."""
    t = torch.tensor([[0.5, 1.0, 1.85, 1.95, 2.5]] * 3)
    weights = torch.tensor([[0.1, 0.2, 0.3, 0.3, 0.1],   # 0.6 ahead of 1.9 m
                            [0.0, 0.0, 0.0, 0.9, 0.1],   # all at the surface or behind it
                            [0.5, 0.5, 0.0, 0.0, 0.0]])  # no depth: not counted
    rays = {"depth": torch.tensor([1.6, 1.6, 0.0]), "z_scale": torch.tensor([0.8, 0.8, 0.8])}
    assert float(free_space_opacity(weights, t, rays, 0.1, 2)) == pytest.approx(0.3)
    assert float(free_space_opacity(weights, t, rays, 0.0, 4)) == pytest.approx((0.9 + 0.9) / 4)  # 1.95 m counts
    none = free_space_opacity(weights, t, {"depth": torch.zeros(3), "z_scale": torch.ones(3)}, 0.1, 0)
    assert float(none) == 0.0


def test_a_step_with_free_space_weight_adds_the_opacity_its_rays_gather_in_front_of_their_surface(tiny_scene):
    """The step's loss grows by free_space_weight x the clip's mean free_space_opacity of the very samples the step
    rendered (its stratified draws, rebuilt here from the clip's generator); the statistics stay reconstruction only."""
    def config(w):
        return from_dict({**TINY, "train_autoencoder": {**TINY["train_autoencoder"], "free_space_weight": w,
                                                        "free_space_margin_m": 0.05, "colour_retention": 0.0}})
    model = RNRMapModel(config(0).model, Variant(True, True))
    plain, _ = training_step(model, [tiny_scene], config(0.0).train_autoencoder, 0, 5)
    penalised, stats = training_step(model, [tiny_scene], config(2.0).train_autoencoder, 0, 5)
    draw = draw_clip([tiny_scene], config(2.0).train_autoencoder, model.cfg, 0, 5, 0)
    rays, M = draw.rays, _clip_map(model, draw)
    with torch.no_grad():
        out = model.renderer.render_rays(M, draw.grid.origin_xy, draw.grid.cell_size, rays["origins"], rays["dirs"],
                                         rays["z_scale"], stratified=True, generator=draw.generator,
                                         with_weights=True)
    surface = rays["depth"] / rays["z_scale"]
    ahead = (out["t"] < (surface - 0.05)[:, None]) & (rays["depth"] > 0)[:, None]
    expected = float((out["weights"] * ahead).sum(dim=1)[rays["depth"] > 0].mean())
    assert expected > 0.01
    assert float((penalised - plain).detach()) == pytest.approx(2.0 * expected, rel=1e-4)
    assert stats["loss"] == pytest.approx(float(plain.detach()), rel=1e-5)


def test_free_space_weight_empties_the_space_in_front_of_the_surface(tiny_scene, tmp_path):
    """30 steps: with the free-space term the rays of clips the run never drew gather less opacity in front of their
    sensor surface."""
    def opacity_ahead(weight: float) -> float:
        found = []
        for model, draw, M in _unseen_clip_maps(tiny_scene, tmp_path, {"free_space_weight": weight}, f"f{weight}"):
            r = draw.rays
            with torch.no_grad():
                out = model.renderer.render_rays(M, draw.grid.origin_xy, draw.grid.cell_size, r["origins"], r["dirs"],
                                                 r["z_scale"], with_weights=True)
            found.append(float(free_space_opacity(out["weights"], out["t"], r, 0.1, int((r["depth"] > 0).sum()))))
        return float(np.mean(found))
    plain, supervised = opacity_ahead(0.0), opacity_ahead(5.0)  # measured: 0.71 and 0.10 (weight 1: 0.69)
    print(f"opacity in front of the surface after 30 steps: plain {plain:.4f}, free-space term {supervised:.4f}")
    assert supervised < 0.8 * plain
