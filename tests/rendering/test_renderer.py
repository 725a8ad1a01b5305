import math
from dataclasses import replace

import pytest
import torch

from rnr.config import RendererConfig
from rnr.rendering import MapRenderer, camera_rays
from rnr.rendering.field import RadianceField
from rnr.rendering.lookup import lookup_latents_nearest_reference, lookup_latents_reference

# the synthetic ground truth: the inside of a box (floor, four walls, ceiling) in a 4 m x 4 m map
LO, HI = torch.tensor([0.5, 0.5, 0.0]), torch.tensor([3.5, 3.5, 2.5])
ORIGIN, S, D = (0.0, 0.0), 0.25, 8
H, W = 24, 32
K = torch.tensor([[28.0, 0.0, (W - 1) / 2], [0.0, 28.0, (H - 1) / 2], [0.0, 0.0, 1.0]])
CFG = RendererConfig(layers=4, width=32, pe_bands=4, samples=24, near=0.1, far=4.0)


@pytest.fixture(autouse=True)
def _one_thread():
    """One intra-op thread: on 2 shared cores, two OpenMP threads waiting on each other ran 5-10x slower."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


def _pose(yaw: float, pitch: float, centre) -> torch.Tensor:
    forward = torch.tensor([math.cos(yaw) * math.cos(pitch), math.sin(yaw) * math.cos(pitch), -math.sin(pitch)])
    right = torch.tensor([math.sin(yaw), -math.cos(yaw), 0.0])
    T = torch.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2] = right, torch.linalg.cross(forward, right), forward
    T[:3, 3] = torch.tensor(centre)
    return T


def _cast_box(origins: torch.Tensor, dirs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Colour [R, 3] and distance [R] where rays from inside the box first hit it."""
    bound = torch.where(dirs > 0, HI, LO)
    t_axis = torch.where(dirs.abs() > 1e-9, (bound - origins) / dirs, torch.full_like(dirs, math.inf))
    t, axis = t_axis.min(dim=-1)
    x, y, z = (origins + t[:, None] * dirs).unbind(-1)
    rgb = torch.stack([0.5 + 0.4 * torch.sin(3.0 * x + 2.0 * z), 0.5 + 0.4 * torch.sin(3.0 * y - 2.5 * z + 1.0),
                       0.5 + 0.4 * torch.cos(2.0 * (x + y))], dim=-1)
    return torch.where((axis == 2)[:, None], 0.6 * rgb, rgb), t


def _scene():
    """Rays, target colours and z-depths of three views from the box's centre."""
    rays = [camera_rays(K, _pose(yaw, 0.35, [2.0, 2.0, 1.2]), H, W) for yaw in (0.3, 2.4, 4.5)]
    origins, dirs, z_scale = (torch.cat(x) for x in zip(*rays, strict=True))
    rgb, dist = _cast_box(origins, dirs)
    return origins, dirs, z_scale, rgb, dist * z_scale


def _evaluate(renderer, latents, scene) -> tuple[float, float]:
    origins, dirs, z_scale, rgb, depth = scene
    with torch.no_grad():
        out = renderer.render_rays(latents, ORIGIN, S, origins, dirs, z_scale)
    psnr = -10.0 * math.log10(((out["rgb"] - rgb) ** 2).mean().item())
    return psnr, (out["depth"] - depth).abs().mean().item()


def _train(steps: int, scene, rays_per_step: int = 256, cfg: RendererConfig = CFG):
    torch.manual_seed(0)
    renderer = MapRenderer(cfg, D)
    latents = torch.nn.Parameter(torch.randn(D, 16, 16))
    optimiser = torch.optim.Adam([*renderer.parameters(), latents], lr=1e-2)
    gen = torch.Generator().manual_seed(0)
    origins, dirs, z_scale, rgb, depth = scene
    losses = []
    for _ in range(steps):
        idx = torch.randint(0, origins.shape[0], (rays_per_step,), generator=gen)
        out = renderer.render_rays(latents, ORIGIN, S, origins[idx], dirs[idx], z_scale[idx],
                                   stratified=True, generator=gen)
        loss = (out["rgb"] - rgb[idx]).abs().mean() + (out["depth"] - depth[idx]).abs().mean() / 10
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
        losses.append(loss.item())
    return renderer, latents, losses


def test_overfitting_a_box_raises_psnr_and_lowers_depth_error():
    scene = _scene()
    torch.manual_seed(0)
    psnr0, err0 = _evaluate(MapRenderer(CFG, D), torch.randn(D, 16, 16), scene)
    renderer, latents, losses = _train(200, scene)
    psnr1, err1 = _evaluate(renderer, latents, scene)
    print(f"PSNR {psnr0:.2f} -> {psnr1:.2f} dB, depth L1 {err0:.3f} -> {err1:.3f} m")
    assert psnr1 > psnr0 + 10.0 and psnr1 > 20.0
    assert err1 < 0.25 * err0 and err1 < 0.15
    # deterministic on the CPU: the same seed gives the same losses
    assert _train(10, scene)[2] == losses[:10]


def _assert_overfits_the_box(cfg: RendererConfig, label: str) -> None:
    """200 steps on the box raise PSNR by 8 dB (to over 20 dB) and cut the depth error to a quarter (under 0.15 m)."""
    scene = _scene()
    torch.manual_seed(0)
    psnr0, err0 = _evaluate(MapRenderer(cfg, D), torch.randn(D, 16, 16), scene)
    renderer, latents, _ = _train(200, scene, cfg=cfg)
    psnr1, err1 = _evaluate(renderer, latents, scene)
    print(f"{label}: PSNR {psnr0:.2f} -> {psnr1:.2f} dB, depth L1 {err0:.3f} -> {err1:.3f} m")
    assert psnr1 > psnr0 + 8.0 and psnr1 > 20.0
    assert err1 < 0.25 * err0 and err1 < 0.15


def test_feature_compositing_overfits_the_box_too():
    """composite = feature (the original RNR-Map's decoder after compositing) learns the box as well."""
    _assert_overfits_the_box(replace(CFG, composite="feature", feature_dim=16), "feature compositing")


def test_feature_compositing_decodes_the_weighted_sum_of_the_sample_features():
    """rgb = decode(sum_i w_i f_i) with the weights of the plain loop, and colour_at = decode(f(point))."""
    from rnr.rendering.volume import sample_depths
    torch.manual_seed(2)
    cfg = replace(CFG, composite="feature", feature_dim=12)
    renderer = MapRenderer(cfg, D)
    latents = torch.randn(D, 16, 16) * 0.3
    origins, dirs, z_scale = camera_rays(K, _pose(0.7, 0.2, [2.0, 2.0, 1.2]), H, W, pixels=torch.arange(0, H * W, 37))
    with torch.no_grad():
        out = renderer.render_rays(latents, ORIGIN, S, origins, dirs)
        t = sample_depths(cfg.near, cfg.far, cfg.samples, 1, stratified=False)[0]
        for r in range(origins.shape[0]):
            pts = origins[r] + t[:, None] * dirs[r]
            lat = lookup_latents_reference(latents, ORIGIN, S, pts[:, :2])
            sigma, feat = renderer.field(lat, (pts[:, :2] - torch.tensor(ORIGIN)) / S, pts[:, 2])
            assert feat.shape == (cfg.samples, 12)
            transmitted, acc_feat = 1.0, torch.zeros(12)
            for i in range(cfg.samples):
                delta = (t[i + 1] - t[i]) if i + 1 < cfg.samples else (cfg.far - t[i])
                alpha = 1.0 - math.exp(-float(sigma[i]) * float(delta))
                acc_feat += transmitted * alpha * feat[i]
                transmitted *= 1.0 - alpha
            torch.testing.assert_close(out["rgb"][r], renderer.field.decode(acc_feat), atol=1e-5, rtol=0)
        colour = renderer.colour_at(latents, ORIGIN, S, pts)
        torch.testing.assert_close(colour, renderer.field.decode(feat), atol=1e-6, rtol=0)
    assert ((out["rgb"] >= 0) & (out["rgb"] <= 1)).all()


def test_normalised_lookup_conditions_the_field_on_the_observed_latent_and_its_weight():
    """lookup = normalised: the field has D + 1 inputs, the latent over observed cells and their weight / gain."""
    from rnr.rendering import lookup_latents_normalised_reference
    torch.manual_seed(3)
    renderer = MapRenderer(replace(CFG, lookup="normalised"), D)
    assert renderer.field.layers[0].film.in_features == D + 1
    latents = torch.randn(D, 16, 16)
    latents[:, :6] = 0.0  # an unobserved band of cells
    points = torch.cat([torch.rand(60, 2) * 4.0, torch.rand(60, 1) * 2.5], dim=1)
    got = renderer.field_latent(latents, torch.tensor(ORIGIN), S, points[:, :2])
    want = lookup_latents_normalised_reference(latents, ORIGIN, S, points[:, :2])
    torch.testing.assert_close(got[:, :-1], want[:, :-1], atol=1e-5, rtol=0)
    torch.testing.assert_close(got[:, -1] * renderer.field.latent_gain, want[:, -1], atol=1e-6, rtol=0)
    origins, dirs, z_scale = camera_rays(K, _pose(0.3, 0.2, [2.0, 2.0, 1.2]), H, W)
    out = renderer.render_rays(latents, ORIGIN, S, origins, dirs, z_scale)
    assert out["rgb"].shape == (H * W, 3) and torch.isfinite(out["depth"]).all()


def test_nearest_lookup_conditions_the_field_on_the_containing_cell_and_overfits_the_box():
    """lookup = nearest: the field sees the latent of the sample's own cell (D inputs), and it still learns the box."""
    cfg = replace(CFG, lookup="nearest")
    renderer = MapRenderer(cfg, D)
    assert renderer.field.layers[0].film.in_features == D
    latents = torch.randn(D, 16, 16)
    points = torch.rand(60, 2) * 4.0
    torch.testing.assert_close(renderer.field_latent(latents, torch.tensor(ORIGIN), S, points),
                               lookup_latents_nearest_reference(latents, ORIGIN, S, points), atol=0, rtol=0)
    _assert_overfits_the_box(cfg, "nearest lookup")


def test_gradients_reach_the_map_latents_under_the_rays_only():
    torch.manual_seed(0)
    renderer = MapRenderer(CFG, D)
    latents = torch.randn(D, 16, 16, requires_grad=True)
    # a camera at (1, 2, 1.2) looking along +x, so rays cross cells with x in [1, 1 + 4] m only
    origins, dirs, z_scale = camera_rays(K, _pose(0.0, 0.0, [1.0, 2.0, 1.2]), H, W)
    out = renderer.render_rays(latents, ORIGIN, S, origins, dirs, z_scale, stratified=True)
    (out["rgb"].sum() + out["depth"].sum()).backward()
    grad = latents.grad.abs().sum(dim=0)  # [U, V]
    assert grad[5:12].sum() > 0
    assert torch.equal(grad[:3], torch.zeros_like(grad[:3]))  # cells behind the camera (x < 0.75 m)


def test_chunking_z_depth_and_render_image_agree():
    torch.manual_seed(0)
    renderer = MapRenderer(CFG, D)
    latents = torch.randn(D, 16, 16)
    T = _pose(1.0, 0.2, [2.0, 1.5, 1.0])
    origins, dirs, z_scale = camera_rays(K, T, H, W)
    with torch.no_grad():
        whole = renderer.render_rays(latents, ORIGIN, S, origins, dirs)
        chunked = renderer.render_rays(latents, ORIGIN, S, origins, dirs, z_scale, chunk=100)
    assert torch.allclose(whole["rgb"], chunked["rgb"], atol=1e-6)
    assert torch.allclose(whole["depth"] * z_scale, chunked["depth"], atol=1e-5)
    assert torch.allclose(whole["acc"], chunked["acc"], atol=1e-6)
    rgb, depth = renderer.render_image(latents, ORIGIN, S, K, T, H, W, chunk=300)
    assert rgb.shape == (H, W, 3) and depth.shape == (H, W)
    assert torch.allclose(rgb.reshape(-1, 3), whole["rgb"], atol=1e-6)
    assert torch.allclose(depth.reshape(-1), chunked["depth"], atol=1e-5)
    assert ((rgb >= 0) & (rgb <= 1)).all() and not rgb.requires_grad


def test_with_weights_gives_the_compositing_weights_and_distances_of_every_sample():
    """The weights and distances that render_rays returns (training's free-space term) are the composite's: they sum to
    the opacity and to the unnormalised depth, chunked or not, and asking for them changes nothing else."""
    torch.manual_seed(0)
    renderer = MapRenderer(CFG, D)
    latents = torch.randn(D, 16, 16)
    origins, dirs, _ = camera_rays(K, _pose(1.0, 0.2, [2.0, 1.5, 1.0]), H, W)
    with torch.no_grad():
        plain = renderer.render_rays(latents, ORIGIN, S, origins, dirs)
        full = renderer.render_rays(latents, ORIGIN, S, origins, dirs, chunk=100, with_weights=True)
    assert set(plain) == {"rgb", "depth", "acc"}
    assert full["weights"].shape == full["t"].shape == (H * W, CFG.samples)
    assert torch.equal(full["t"][0], full["t"][-1]) and bool((full["t"].diff(dim=1) > 0).all())  # bin midpoints
    assert torch.allclose(full["weights"].sum(dim=1), full["acc"], atol=1e-6)
    assert torch.allclose((full["weights"] * full["t"]).sum(dim=1), full["depth"], atol=1e-5)
    for key in plain:
        assert torch.allclose(plain[key], full[key], atol=1e-6)


def test_latent_rms_scales_the_latent_that_reaches_the_film_layers():
    """latent_rms r: the field sees latent * r sqrt(D), so a unit-norm latent has RMS r per dimension."""
    torch.manual_seed(0)
    field = RadianceField(CFG, D)
    quarter = RadianceField(replace(CFG, latent_rms=0.25), D)
    quarter.load_state_dict(field.state_dict())
    latent = torch.nn.functional.normalize(torch.randn(50, D), dim=1)
    cell_xy, z = torch.rand(50, 2) * 16, torch.rand(50) * 2.5
    sigma, rgb = field(latent * 0.25, cell_xy, z)
    sigma_q, rgb_q = quarter(latent, cell_xy, z)
    assert torch.allclose(sigma, sigma_q, atol=1e-6) and torch.allclose(rgb, rgb_q, atol=1e-6)
    assert field.latent_gain == pytest.approx(math.sqrt(D))
    film_input = []
    field.layers[0].film.register_forward_hook(lambda _m, args, _out: film_input.append(args[0]))
    field(latent, cell_xy, z)
    assert film_input[0].pow(2).mean().sqrt().item() == pytest.approx(1.0, rel=1e-4)


def test_colour_at_is_the_field_colour_at_the_reference_lookups_latent():
    """colour_at = the field's colour at the bilinear latent of the per-point reference lookup."""
    torch.manual_seed(1)
    renderer = MapRenderer(CFG, D)
    latents = torch.randn(D, 16, 16) * 0.2
    points = torch.cat([torch.rand(40, 2) * 4.0, torch.rand(40, 1) * 2.5], dim=1)
    colour = renderer.colour_at(latents, ORIGIN, S, points)
    latent = lookup_latents_reference(latents, ORIGIN, S, points[:, :2])
    expected = renderer.field(latent, (points[:, :2] - torch.tensor(ORIGIN)) / S, points[:, 2])[1]
    torch.testing.assert_close(colour, expected, atol=1e-6, rtol=0)
    assert colour.shape == (40, 3) and float(colour.detach().std()) > 0


def test_height_band_weights_are_hats_that_sum_to_one():
    """B hat functions over [0, 3] m: 1 at a band's centre, shared linearly between two centres, 1 beyond the ends."""
    from rnr.rendering.field import height_band_weights
    z = torch.tensor([-1.0, 0.0, 0.1875, 0.375, 0.5625, 1.5, 2.8125, 3.0, 9.0])
    w = height_band_weights(z, 8)  # centres 0.1875, 0.5625, ..., 2.8125 m
    torch.testing.assert_close(w.sum(dim=1), torch.ones(len(z)))
    assert w[0, 0] == 1 and w[1, 0] == 1 and w[2, 0] == 1  # below and at the first centre
    torch.testing.assert_close(w[3, :2], torch.tensor([0.5, 0.5]))  # half way between the first two centres
    assert w[4, 1] == 1 and w[6, 7] == 1 and w[7, 7] == 1 and w[8, 7] == 1
    assert (w >= 0).all() and ((w > 0).sum(dim=1) <= 2).all()


@pytest.mark.parametrize("composite", ["rgb", "feature"])
def test_colour_bands_start_as_the_field_without_them_and_add_a_banded_linear_read_out(composite):
    """A fresh field with colour_bands has the same outputs as without (A_b = 0, the other layers' weights the same);
    with A_b set, the head's output gains sum_b hat_b(z) A_b [latent, 1] before the sigmoid."""
    from rnr.rendering.field import height_band_weights
    cfg = replace(CFG, composite=composite, feature_dim=6)
    torch.manual_seed(3)
    plain = RadianceField(cfg, D)
    torch.manual_seed(3)
    banded = RadianceField(replace(cfg, colour_bands=4), D)
    latent, cell_xy, z = torch.randn(50, D) * 0.3, torch.rand(50, 2) * 10, torch.rand(50) * 3.5 - 0.2
    with torch.no_grad():
        sigma0, out0 = plain(latent, cell_xy, z)
        sigma1, out1 = banded(latent, cell_xy, z)
        torch.testing.assert_close((sigma1, out1), (sigma0, out0), atol=0, rtol=0)
        banded.banded.weight.normal_()
        banded.banded.bias.normal_()
        sigma2, out2 = banded(latent, cell_xy, z)
        h = plain.encode(cell_xy, z)  # the head's pre-activation, recomputed by hand
        x, scaled = h, latent * plain.latent_gain
        for i, layer in enumerate(plain.layers):
            if i == plain.skip:
                h = torch.cat([h, x], dim=-1)
            h = torch.nn.functional.leaky_relu(layer(h, scaled), 0.2)
        per_band = banded.banded(scaled).view(50, 4, -1)
        raw = plain.color(h) + sum(height_band_weights(z, 4)[:, b, None] * per_band[:, b] for b in range(4))
    torch.testing.assert_close(sigma2, sigma0)
    torch.testing.assert_close(out2, raw if composite == "feature" else torch.sigmoid(raw))


def test_colour_bands_overfit_the_box_too():
    """The banded linear colour read-out trains with the rest (feature compositing, 4 bands)."""
    _assert_overfits_the_box(replace(CFG, composite="feature", feature_dim=16, colour_bands=4), "colour bands")
