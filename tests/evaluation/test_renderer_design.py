"""studies/renderer_design: its axes, each design's baseline on the same seed, the summary and its table."""

import json

import pytest
import torch

from rnr.config import Config, ConfigError
from studies.renderer_design import aggregate, design

FOUND = {"paper": {}, "feature": {"model.renderer.composite": "feature"},
         "paper_seed1": {"train_seed": 1}, "feature_seed1": {"model.renderer.composite": "feature", "train_seed": 1}}


def _own(monkeypatch, **own):
    monkeypatch.setattr(design, "study_file", lambda _name: own)


def test_designs_follow_compare_and_reject_unknown_names_and_an_uncompared_baseline(monkeypatch):
    _own(monkeypatch, designs=FOUND, compare=["feature", "paper"], baseline="paper")
    assert list(design.designs()) == ["feature", "paper"]
    _own(monkeypatch, designs=FOUND, compare=["feature", "nope"], baseline="paper")
    with pytest.raises(ConfigError, match="compare"):
        design.designs()
    _own(monkeypatch, designs=FOUND, compare=["feature"], baseline="paper")
    with pytest.raises(ConfigError, match="baseline 'paper' is not compared"):
        design.designs()
    _own(monkeypatch, designs=[1], compare=["feature"], baseline="paper")
    with pytest.raises(ConfigError, match="designs must map"):
        design.designs()


def test_design_config_applies_the_changes_strictly(monkeypatch):
    _own(monkeypatch, designs={**FOUND, "bad": {"model.renderer.nope": 1}}, compare=["paper", "feature", "bad"],
         baseline="paper")
    assert design.design_config(Config(), "feature").model.renderer.composite == "feature"
    assert design.design_config(Config(), "paper") == Config()
    with pytest.raises(ConfigError, match="model.renderer.nope"):
        design.design_config(Config(), "bad")
    with pytest.raises(ConfigError, match="unknown design 'other'"):
        design.design_config(Config(), "other")


def test_each_design_meets_the_baseline_on_its_own_seed():
    assert aggregate.baseline_of("feature", FOUND, "paper") == "paper"
    assert aggregate.baseline_of("feature_seed1", FOUND, "paper") == "paper_seed1"
    assert aggregate.baseline_of("paper_seed1", FOUND, "paper") == "paper_seed1"
    with pytest.raises(ConfigError, match="no baseline to meet"):
        aggregate.baseline_of("feature_seed1", {k: FOUND[k] for k in ("paper", "feature_seed1")}, "paper")


def test_summary_and_table_from_the_evaluations(tmp_path):
    for name, psnr in (("paper", 19.0), ("feature", 20.0), ("paper_seed1", 18.5), ("feature_seed1", 19.0)):
        (tmp_path / name).mkdir()
        full = {"psnr": psnr, "ssim": 0.5, "oracle_psnr": 21.0, "psnr_over_oracle": psnr - 21.0, "depth_abs_m": 0.3,
                "frames": 120}
        scenes = {"a": {"full": {"psnr": psnr}}, "b": {"full": {"psnr": 20.0 if "seed1" in name else psnr - 1.0}}}
        (tmp_path / name / "eval_recon_true_true.json").write_text(
            json.dumps({"full": full, "seen": {**full, "psnr": psnr + 0.2}, "scenes": scenes}))
    out = aggregate.summarise(tmp_path, FOUND, ["true_true"], "paper")
    assert out["vs_baseline"]["feature"]["true_true"]["psnr"] == pytest.approx(1.0)
    assert out["vs_baseline"]["feature_seed1"]["against"] == "paper_seed1"
    assert out["vs_baseline"]["feature_seed1"]["true_true"]["psnr"] == pytest.approx(0.5)
    assert out["vs_baseline"]["feature"]["true_true"]["scenes_ahead"] == 2
    assert out["vs_baseline"]["feature_seed1"]["true_true"]["scenes_ahead"] == 1
    assert set(out["vs_baseline"]) == {"feature", "feature_seed1"}
    assert out["runs"]["paper"]["true_true"]["seen_minus_full"] == pytest.approx(0.2)
    table = aggregate.markdown(out, FOUND).splitlines()
    assert len(table) == 6
    changes = "`model.renderer.composite: feature`, `train_seed: 1`"
    assert f"| feature_seed1 | {changes} | true_true | 19.00 dB | -2.00 |" in table[5]
    assert table[5].endswith("| +0.50 dB (paper_seed1) | 1 of 2 |") and table[2].endswith("|  |  |")
    (tmp_path / "paper" / "eval_recon_true_true.json").unlink()  # not evaluated yet: a row that says so, no pair
    partial = aggregate.summarise(tmp_path, FOUND, ["true_true"], "paper")
    assert partial["runs"]["paper"]["true_true"] is None and "feature" not in partial["vs_baseline"]
    assert partial["vs_baseline"]["feature_seed1"]["true_true"]["psnr"] == pytest.approx(0.5)
    rows = aggregate.markdown(partial, FOUND).splitlines()
    assert "not run" in rows[2] and rows[2].count("|") == rows[3].count("|") and rows[3].endswith("|  |  |")
    for name in ("feature", "paper_seed1", "feature_seed1"):
        (tmp_path / name / "eval_recon_true_true.json").unlink()
    with pytest.raises(ConfigError, match="no eval_recon"):
        aggregate.summarise(tmp_path, FOUND, ["true_true"], "paper")


def test_banded_read_out_recovers_a_colour_per_height_band_that_one_block_cannot():
    """A colour that is a different linear function of the latent in each band: the 8-band read-out recovers it
    exactly, one block of weights does not; frame_psnr averages per frame."""
    from studies.renderer_design import map_colour
    gen = torch.Generator().manual_seed(0)
    latent, band = torch.randn(4000, 5, generator=gen), torch.randint(0, 8, (4000,), generator=gen)
    A = torch.randn(8, 6, 3, generator=gen) * 0.05
    colour = 0.5 + torch.einsum("nd,ndc->nc", torch.cat([latent, torch.ones(4000, 1)], 1), A[band])
    frame = torch.arange(4000) // 1000
    w8 = map_colour.fit_readout(map_colour.design_matrix(latent, band, 8), colour)
    w1 = map_colour.fit_readout(map_colour.design_matrix(latent, band, 1), colour)
    fit8 = map_colour.frame_psnr(map_colour.design_matrix(latent, band, 8) @ w8, colour, frame)
    fit1 = map_colour.frame_psnr(map_colour.design_matrix(latent, band, 1) @ w1, colour, frame)
    assert fit8 > 60 and fit1 < fit8 - 20
    flat = map_colour.frame_mean_colour(colour, frame)
    torch.testing.assert_close(flat[:1000], colour[:1000].mean(0).expand(1000, 3))
    inside = colour.clamp(0.2, 0.8)  # an error of 0.1 everywhere (pred is clamped to [0, 1]): 20 dB
    assert map_colour.frame_psnr(inside + 0.1, inside, frame) == pytest.approx(20.0, abs=1e-4)


def test_readouts_and_table_from_samples(monkeypatch):
    """readouts scores the held test pixels only; the table gives every score over the mean colour."""
    from studies.renderer_design import map_colour, map_colour_table
    gen = torch.Generator().manual_seed(1)

    def samples(n):
        colour = torch.rand(n, 3, generator=gen)
        pixel = torch.cat([colour, torch.randn(n, 2, generator=gen) * 0.01], 1)  # the pixel's latent holds its colour
        return {"pixel": pixel, "cell": pixel * 0.5, "lookup": pixel[:, :4], "band": torch.randint(0, 8, (n,)),
                "colour": colour, "field": colour.mean(0).expand(n, 3), "table1": colour, "table8": colour,
                "held": torch.arange(n) % 4 != 0, "frame": torch.arange(n) // 100}
    r = map_colour.readouts(samples(800), samples(400))
    assert r["pixels"] == 300
    assert r["pixel_1"] > 35 and r["cell_1"] > 35  # the cells' latents are a scaled copy: refitting recovers it
    assert r["pixel_on_cell_1"] < r["cell_1"] - 3  # the pixels' read-out on the halved latents does not
    assert r["field"] == pytest.approx(r["mean_colour"], abs=0.3)
    table = map_colour_table.table_markdown({"d": {"true_true": r, "false_false": None}})
    row = table.splitlines()[2]
    assert row.startswith("| d | true_true | 300 | ") and f"{r['pixel_1'] - r['mean_colour']:+.2f} / " in row
    assert "not run" in table.splitlines()[3] and table.splitlines()[3].count("|") == row.count("|")
    _own(monkeypatch, designs=FOUND, compare=["paper", "feature"], baseline="paper",
         map_colour={"designs": ["feature", "nope"]})
    monkeypatch.setattr(map_colour, "study_file", design.study_file)
    with pytest.raises(ConfigError, match=r"map_colour.designs \['nope'\]"):
        map_colour.probe_settings()
    _own(monkeypatch, designs=FOUND, compare=["paper", "feature"], baseline="paper",
         map_colour={"designs": ["feature"]})
    monkeypatch.setattr(map_colour, "study_file", design.study_file)
    assert map_colour.probe_settings() == (["feature"], 6, 10)


def test_uniform_weight_map_is_the_map_with_every_logit_zero():
    """uniform_weight_map builds the map build_scene_map builds when the weight head gives 0 everywhere (a fresh
    head), and a different one once the head discriminates; readouts scores cell_uniform only when it is sampled,
    and the table marks its absence."""
    from rnr.config import from_dict
    from rnr.evaluation.recon import build_scene_map
    from rnr.model import RNRMapModel, Variant
    from studies.renderer_design import map_colour, map_colour_table
    from tests.reliability.tiny_project import TINY_PARAMS, tiny_frames
    cfg, scene = from_dict(TINY_PARAMS), tiny_frames(13)
    torch.manual_seed(0)
    model = RNRMapModel(cfg.model, Variant(weight=True, pe=True)).eval()
    fresh, _ = build_scene_map(model, scene, cfg)
    torch.testing.assert_close(map_colour.uniform_weight_map(model, scene, cfg).S, fresh.S)
    with torch.no_grad():
        model.encoder.logit_head.weight.normal_(0.0, 1.0)
    weighted, _ = build_scene_map(model, scene, cfg)
    uniform = map_colour.uniform_weight_map(model, scene, cfg)
    torch.testing.assert_close(uniform.S, fresh.S)  # the latents do not depend on the logit head
    assert not torch.allclose(weighted.S, fresh.S)
    gen = torch.Generator().manual_seed(2)

    def samples(n, with_uniform):
        colour = torch.rand(n, 3, generator=gen)
        out = {"pixel": colour, "cell": colour, "lookup": colour, "band": torch.zeros(n, dtype=torch.long),
               "colour": colour, "field": colour, "table1": colour, "table8": colour,
               "held": torch.ones(n, dtype=torch.bool), "frame": torch.arange(n) // 50}
        return out | ({"cell_uniform": colour * 0.5} if with_uniform else {})
    assert "cell_uniform_1" not in map_colour.readouts(samples(200, False), samples(100, False))
    r = map_colour.readouts(samples(200, True), samples(100, True))
    assert r["cell_uniform_1"] > 35
    table = map_colour_table.table_markdown({"d": {"true_true": r, "false_false": map_colour.readouts(
        samples(200, False), samples(100, False))}})
    rows = table.splitlines()
    assert f"{r['cell_uniform_1'] - r['mean_colour']:+.2f} / " in rows[2] and "| – |" in rows[3]
    assert rows[2].count("|") == rows[3].count("|") == rows[0].count("|")


def test_render_samples_settings_and_figure(monkeypatch, tmp_path):
    """render_settings rejects a malformed section and an uncompared design; sample_figure writes a PNG with a row
    per frame."""
    import matplotlib.image
    import numpy as np

    from studies.renderer_design import render_samples
    for bad in ({"designs": ["feature"], "scene": "s"}, {"designs": [], "scene": "s", "frames": [1]}):
        _own(monkeypatch, designs=FOUND, compare=["paper", "feature"], baseline="paper", render_samples=bad)
        monkeypatch.setattr(render_samples, "study_file", design.study_file)
        with pytest.raises(ConfigError, match="render_samples must hold"):
            render_samples.render_settings()
    _own(monkeypatch, designs=FOUND, compare=["paper", "feature"], baseline="paper",
         render_samples={"designs": ["nope"], "scene": "s", "frames": [1]})
    monkeypatch.setattr(render_samples, "study_file", design.study_file)
    with pytest.raises(ConfigError, match=r"render_samples.designs \['nope'\]"):
        render_samples.render_settings()
    rng = np.random.default_rng(0)
    gt = rng.integers(0, 255, (2, 12, 16, 3), dtype=np.uint8)
    samples = {"frames": np.array([3, 7]), "gt": gt, "pred": gt // 2, "oracle": np.full_like(gt, 128),
               "depth": rng.random((2, 12, 16)).astype(np.float32), "gt_depth": np.full((2, 12, 16), 2000, np.uint16)}
    out = tmp_path / "fig.png"
    render_samples.sample_figure(samples, "t", out)
    height, width = matplotlib.image.imread(out).shape[:2]
    assert width > height > 0


def test_surface_render_settings_images_and_figure(monkeypatch, tmp_path):
    """surface_settings rejects a malformed section and an uncompared design. field_images: with the sensor's depth
    set to the rendered depth, the field at the true point is the field at the rendered depth (to the millimetre's
    rounding); where the sensor has no depth it is the render. The summary's margins are over the mean colour, and the
    figure is a PNG with a row per frame."""
    import matplotlib.image
    import numpy as np

    from rnr.config import from_dict
    from rnr.evaluation.recon import build_scene_map
    from rnr.model import RNRMapModel, Variant
    from studies.renderer_design import surface_render
    from tests.reliability.tiny_project import TINY_PARAMS, tiny_frames
    for bad in ({"designs": ["feature"], "scenes": 3}, {"designs": ["feature"], "scenes": 0, "stride": 2}):
        _own(monkeypatch, designs=FOUND, compare=["paper", "feature"], baseline="paper", surface_render=bad)
        monkeypatch.setattr(surface_render, "study_file", design.study_file)
        with pytest.raises(ConfigError, match="surface_render must hold"):
            surface_render.surface_settings()
    _own(monkeypatch, designs=FOUND, compare=["paper", "feature"], baseline="paper",
         surface_render={"designs": ["nope"], "scenes": 1, "stride": 2})
    monkeypatch.setattr(surface_render, "study_file", design.study_file)
    with pytest.raises(ConfigError, match=r"surface_render.designs \['nope'\]"):
        surface_render.surface_settings()

    cfg, scene = from_dict(TINY_PARAMS), tiny_frames(13)
    torch.manual_seed(0)
    model = RNRMapModel(cfg.model, Variant(weight=True, pe=True)).eval()
    with torch.no_grad():
        model.renderer.field.density.bias.fill_(4.0)  # a fresh field is nearly empty; make its rays stop
    gmap, _ = build_scene_map(model, scene, cfg)
    first = surface_render.field_images(model, gmap, scene.K, scene.poses[4], scene.depth[4])
    rendered_mm = np.round(first["depth"] * 1000.0).astype(np.uint16)
    rendered_mm[:3] = 0  # no depth in the top rows
    again = surface_render.field_images(model, gmap, scene.K, scene.poses[4], rendered_mm)
    np.testing.assert_array_equal(again["render"], first["render"])
    np.testing.assert_array_equal(again["field_true"][:3], first["render"][:3])
    diff = np.abs(again["field_true"][3:].astype(int) - first["field_rendered"][3:].astype(int))
    assert diff.mean() < 0.2 and diff.max() <= 4  # 0.5 mm moves a random field's colour by a few levels at most
    assert not np.array_equal(first["field_true"], first["field_rendered"])  # the sensor's surface is elsewhere
    per_frame = [surface_render.frame_scores(first, scene.rgb[4]), surface_render.frame_scores(again, scene.rgb[4])]
    summary = surface_render.summarise(per_frame)
    assert summary["frames"] == 2
    assert summary["render_over_oracle"] == pytest.approx(summary["render"] - summary["oracle"])
    out = tmp_path / "fig.png"
    surface_render.surface_figure([(4, scene.rgb[4], first), (5, scene.rgb[4], again)], "t", out)
    height, width = matplotlib.image.imread(out).shape[:2]
    assert width > height > 0
