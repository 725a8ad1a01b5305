"""Every benchmark component at tiny sizes: it runs and returns finite positive timings; the suite's
report, table and figures; the scaling fits on synthetic data."""

import json
import math
from pathlib import Path

import numpy as np
import pytest
import torch

from rnr.bench import components as comp
from rnr.bench.figures import plot_components, plot_scaling
from rnr.bench.localization import localization_case, localization_parts, particle_filter_update
from rnr.bench.scaling import area_log_area_ratio, fit_power_law, map_size_summary, scaling_curves
from rnr.bench.suite import HEADLINE, markdown_table, quick_config, run_bench
from rnr.bench.tracking import (
    GSN_RENDERER,
    goal_check,
    gsn_renderer_config,
    loc_nerf_step,
    localization_step,
    navigation_decision,
    optim_step,
)
from rnr.config import Config, deep_merge, from_dict, to_dict

TINY = {
    "synthetic": {"width": 64, "height": 48, "fx": 57.76, "fy": 57.76, "cx": 31.9, "cy": 24.3, "max_rooms": 1},
    "resize": {"focal": 32.0},
    "model": {"map": {"size": 24}, "encoder": {"latent_dim": 8, "width": 8, "pe_bands": 2},
              "renderer": {"layers": 2, "width": 16, "pe_bands": 2, "samples": 4}},
    "localizer": {"window": 8, "rotations": 4, "feature_dim": 4, "unet_width": 4, "unet_levels": 1,
                  "head_width": 2},
    "particle_filter": {"particles": 50},
    "loc_nerf": {"max_particles": 20, "batch_pixels": 8, "downsample": 2},
    "optim": {"iterations": 2, "rays": 16},
    "bench": {"warmup": 1, "repeats": 2, "max_seconds": 1.0, "min_repeats": 1, "map_sizes": [16, 24],
              "rotations": [4, 8], "particles": [10, 20], "frames": [2, 3]},
}
CPU = torch.device("cpu")


@pytest.fixture(scope="module")
def cfg() -> Config:
    torch.set_num_threads(1)
    return from_dict(deep_merge(to_dict(Config()), TINY))


@pytest.fixture(scope="module")
def case(cfg):
    return localization_case(cfg, CPU)


def check(result, name=None):
    t = result.timing
    assert name is None or result.name == name
    assert t.n >= 1
    for v in (t.median_ms, t.p10_ms, t.p90_ms):
        assert math.isfinite(v) and v > 0
    assert t.p10_ms <= t.median_ms <= t.p90_ms
    d = result.to_dict()
    assert {"name", "median_ms", "p10_ms", "p90_ms", "n", "threads", "peak_mb", "device", "sizes", "note"} <= set(d)
    json.dumps(d)


def test_data_mapping_and_rendering_components(cfg):
    for fn, name in ((comp.synthetic_render, "synthetic_render"), (comp.resize_frame, "resize_frame"),
                     (comp.f_reg, "f_reg"), (comp.render_image, "render_image")):
        r = fn(cfg, CPU)
        check(r, name)
    r = comp.mapping(cfg, 3, CPU)
    check(r, "mapping_3")
    assert r.sizes["frames"] == 3
    assert "untrained" in comp.f_reg(cfg, CPU).note


def test_localization_parts_and_filter(cfg, case):
    parts = localization_parts(cfg, CPU, case)
    names = [p.name for p in parts]
    assert names == ["loc_encoder", "loc_query_map", "loc_f_q", "loc_rotations", "loc_correlation", "loc_f_e",
                     "loc_heatmap", "loc_key_map"]
    for p in parts:
        check(p)
        assert p.sizes["rotations"] == 4
    r = particle_filter_update(cfg, 30, CPU, case)
    check(r, "pf_update_30")
    assert r.sizes["particles"] == 30


def test_localizers_and_navigation_on_one_frame(cfg, case):
    check(localization_step(cfg, case, particle_filter=True), "localization_pf_step")
    check(localization_step(cfg, case, particle_filter=False), "localization_corr_step")
    r = loc_nerf_step(cfg, case)
    check(r, "loc_nerf_step")
    assert r.sizes["particles"] == 20
    check(optim_step(cfg, case), "optim_step")
    plan, follow, act = navigation_decision(cfg, case)
    check(plan, "nav_decide_plan")
    check(follow, "nav_decide")
    check(act, "nav_act_plan")


def test_the_goal_check_is_timed_with_and_without_pruning_the_keyframe_shares(cfg, case):
    pruned, every = goal_check(cfg, case)
    check(pruned, "goal_check")
    check(every, "goal_check_all_shares")
    sizes = pruned.sizes
    assert sizes["keyframes"] >= 1 and sizes["scan_points"] > 0 and sizes["search_poses"] > 0
    assert 1 <= sizes["scored_shares"] <= sizes["candidates"]


def test_scaling_curves_at_tiny_sizes(cfg, case):
    s = scaling_curves(cfg, CPU, case)
    assert s["map_size"]["sides"] == [16, 24] and len(s["map_size"]["heatmap_ms"]) == 2
    assert len(s["rotations"]["heatmap_ms"]) == 2 and len(s["particles"]["update_ms"]) == 2
    assert len(s["frames"]["mapping_ms"]) == 2
    assert all(np.isfinite(s["map_size"]["heatmap"]["fit_vs_area"]["exponent"]) for _ in [0])
    json.dumps(s)


def test_power_law_fit_recovers_exponents():
    x = np.array([64, 128, 256, 512], np.float64)
    fit = fit_power_law(x ** 2, 3.0 * (x ** 2) ** 1.5)
    assert fit["exponent"] == pytest.approx(1.5) and fit["coefficient"] == pytest.approx(3.0)
    assert fit["r2"] == pytest.approx(1.0)
    with pytest.raises(ValueError, match="two distinct"):
        fit_power_law([5, 5], [1, 2])


def test_area_log_area_ratio_tells_fft_like_growth_from_faster_growth():
    sides = np.array([64, 128, 256, 512], np.float64)
    area = sides ** 2
    fft_like = 0.01 * area * np.log(area) + 50.0  # A log A plus a constant overhead
    assert area_log_area_ratio(sides, fft_like)[0] == 1.0
    assert map_size_summary(list(sides), list(fft_like))["within_area_log_area"]
    quadratic = 1e-6 * area ** 2  # grows like A^2: faster than A log A
    summary = map_size_summary(list(sides), list(quadratic))
    assert not summary["within_area_log_area"]
    assert summary["fit_vs_area"]["exponent"] == pytest.approx(2.0)


def test_suite_report_table_and_figures(cfg, tmp_path):
    report = run_bench(cfg, CPU)
    b = report["bench"]
    for key in HEADLINE:
        assert b[key] > 0
    assert b["loc_nerf_ratio"] == pytest.approx(b["loc_nerf_ms"] / b["localization_pf_ms"], rel=1e-3)
    assert b["optim_ratio"] == pytest.approx(b["optim_ms"] / b["localization_pf_ms"], rel=1e-3)
    # the rendering baselines again with a GSN-sized renderer, in the same run (bench.gsn_renderer, on by default)
    for base in ("loc_nerf", "optim"):
        component = report["components"][f"{base}_step_gsn"]
        assert component["sizes"]["renderer"] == GSN_RENDERER
        assert report["components"][f"{base}_step"]["sizes"]["renderer"]["width"] == cfg.model.renderer.width
        assert b[f"{base}_gsn_ms"] == pytest.approx(component["median_ms"], rel=1e-3)
        assert b[f"{base}_gsn_ratio"] == pytest.approx(b[f"{base}_gsn_ms"] / b["localization_pf_ms"], rel=1e-3)
    assert b["device"] == "cpu" and b["threads"] == torch.get_num_threads() and b["cpu_model"]
    text = json.dumps(report, allow_nan=False)
    assert "localization_pf_step" in text
    table = markdown_table(report)
    assert "| f_reg |" in table and "loc_nerf_ratio" in table and "| loc_nerf_gsn_ratio |" in table
    roof, fast = report["roofline"], report["roofline"]["bfloat16"]
    assert roof["encoder_gflop"] > 0 and 0 < roof["encoder_fraction_of_matmul"]
    assert fast["f_reg_ms_speedup"] > 0 and -1 <= fast["latent_cos_min"] <= fast["latent_cos_median"] <= 1 + 1e-6
    assert "bfloat16 + channels-last encoder" in table and "| encoder width |" in table
    # float32 channels-last changes the convolutions' summation order only: latents agree to float32 rounding
    fast32 = roof["float32_channels_last"]
    assert fast32["latent_cos_min"] > 0.99999 and fast32["localization_pf_ms_speedup"] > 0
    assert "float32 + channels-last encoder" in table
    from rnr.inference.fast_encoder import cpu_bfloat16_native

    env = report["environment"]
    assert env["cpu_capability"] == torch.backends.cpu.get_cpu_capability()
    assert env["cpu_bfloat16_native"] == cpu_bfloat16_native()
    word = {True: "native", False: "emulated", None: "unknown"}[env["cpu_bfloat16_native"]]
    assert f"({env['cpu_capability']}; bfloat16 {word})" in table.splitlines()[0]
    assert ("is emulated on this CPU" in table) == (env["cpu_bfloat16_native"] is False)
    plot_components(report["components"], tmp_path / "c.png", "components")
    plot_scaling(report["scaling"], tmp_path / "s.png", "scaling")
    assert (tmp_path / "c.png").stat().st_size > 0 and (tmp_path / "s.png").stat().st_size > 0


def test_gsn_renderer_sizes_are_the_paper_profiles():
    import yaml

    paper = yaml.safe_load(open("configs/paper.yaml"))["model"]["renderer"]
    assert {k: paper[k] for k in GSN_RENDERER} == GSN_RENDERER


def test_gsn_renderer_config_changes_only_the_renderer_sizes(cfg):
    gsn = gsn_renderer_config(cfg)
    assert {k: getattr(gsn.model.renderer, k) for k in GSN_RENDERER} == GSN_RENDERER
    assert gsn.model.renderer.near == cfg.model.renderer.near and gsn.model.renderer.far == cfg.model.renderer.far
    assert gsn.model.encoder == cfg.model.encoder and gsn.loc_nerf == cfg.loc_nerf and gsn.bench == cfg.bench
    assert gsn_renderer_config(gsn) is None  # already GSN-sized (the paper profile): nothing to time twice


def test_gsn_rows_only_when_switched_on_and_measured(cfg):
    import dataclasses

    from rnr.reporting.bench_table import bench_latex, bench_markdown

    off = dataclasses.replace(cfg, bench=dataclasses.replace(quick_config(cfg).bench, gsn_renderer=False))
    report = run_bench(off, CPU)
    assert not [k for k in (*report["bench"], *report["components"]) if "gsn" in k]
    assert "gsn" not in markdown_table(report)

    bench = {"f_reg_ms": 9.7, "localization_pf_ms": 28.7, "loc_nerf_ms": 287.0, "optim_ms": 57.4,
             "loc_nerf_ratio": 10.0, "optim_ratio": 2.0}
    md, tex = bench_markdown(bench), bench_latex(bench)
    assert "GSN" not in md and "GSN" not in tex
    bench |= {"loc_nerf_gsn_ms": 5740.0, "optim_gsn_ms": 287.0, "loc_nerf_gsn_ratio": 200.0, "optim_gsn_ratio": 10.0}
    md, tex = bench_markdown(bench), bench_latex(bench)
    assert "| Loc-NeRF time / ours, GSN-sized renderer | 200.0× | 69.2× |" in md
    assert "| Loc-NeRF, per frame, GSN-sized renderer | 5740.0 | 0.17 | 2340.0 | 0.43 |" in md
    assert "configs/paper.yaml" in md and r"Loc-NeRF / ours, GSN-sized & \multicolumn{2}{c|}{200.0$\times$}" in tex


def test_quick_config_keeps_two_points_per_curve():
    q = quick_config(Config()).bench
    assert q.map_sizes == [64, 128] and q.frames == [10, 50] and q.min_repeats == 1 and q.repeats == 3


def test_bench_stage_writes_what_the_report_stage_reads(cfg, tmp_path, monkeypatch):
    from rnr.reporting.bench_table import bench_metrics
    from stages import bench as stage

    monkeypatch.chdir(tmp_path)
    out, table, components, scaling = (Path(p) for p in ("reports/bench.json", "reports/tables/bench_components.md",
                                                        "reports/figures/bench_components.png",
                                                        "reports/figures/bench_scaling.png"))
    summary = stage.main(cfg, out, table, components, scaling)
    assert "F_reg" in summary
    for path in (out, table, components, scaling):
        assert (tmp_path / path).stat().st_size > 0
    data = json.loads((tmp_path / out).read_text())
    metrics, device = bench_metrics(data, out)
    assert device == "cpu"
    assert metrics["loc_nerf_ratio"] == pytest.approx(metrics["loc_nerf_ms"] / metrics["localization_pf_ms"], rel=1e-3)
    for name in ("f_reg", "localization_pf_step", "loc_nerf_step", "optim_step", "render_image", "pf_update_50"):
        assert {"median_ms", "p10_ms", "p90_ms"} <= set(data["components"][name])
    assert data["environment"]["threads"] == torch.get_num_threads()
