"""The encoder's multiply-add count and the roofline summary of the bench."""

import dataclasses

import pytest
import torch

from rnr.bench.roofline import (
    conv_macs,
    encoder_macs_reference,
    encoder_widths,
    matmul_rate,
    roofline_summary,
)
from rnr.config import EncoderConfig, load_params
from rnr.mapping import MapEncoder


@pytest.mark.parametrize("weight,pe,h,w", [(True, True, 113, 152), (False, False, 20, 31), (True, False, 8, 8)])
def test_conv_macs_counts_every_convolution_of_the_encoder(weight, pe, h, w):
    cfg = EncoderConfig(latent_dim=8, width=12, pe_bands=2)
    encoder = MapEncoder(cfg, weight=weight, pe=pe).eval()
    rgb, depth = torch.rand(1, 3, h, w), torch.rand(1, 1, h, w) * 4
    position = torch.rand(1, encoder.in_channels - 4, h, w) if pe else None
    macs = conv_macs(encoder, rgb, depth, position)
    assert macs == encoder_macs_reference(encoder.in_channels, 12, 8, weight, h, w)
    # a batch of two costs twice as much; hooks are gone afterwards
    two = conv_macs(encoder, rgb.repeat(2, 1, 1, 1), depth.repeat(2, 1, 1, 1),
                    None if position is None else position.repeat(2, 1, 1, 1))
    assert two == 2 * macs
    assert all(not m._forward_hooks for m in encoder.modules())


def test_encoder_widths_and_matmul_give_a_roofline_summary():
    cfg = load_params()
    b = dataclasses.replace(cfg.bench, warmup=0, repeats=1, max_seconds=0.5, min_repeats=1, memory=False)
    cfg = dataclasses.replace(cfg, bench=b)
    widths = encoder_widths(cfg, "cpu", [8, cfg.model.encoder.width])
    assert [r.sizes["width"] for r in widths] == [8, cfg.model.encoder.width]
    assert widths[0].sizes["gflop"] < widths[1].sizes["gflop"]
    in_channels = MapEncoder(cfg.model.encoder, weight=cfg.weight, pe=cfg.pe).in_channels
    assert widths[1].sizes["in_channels"] == in_channels
    expected = 2 * encoder_macs_reference(in_channels, cfg.model.encoder.width, cfg.model.encoder.latent_dim,
                                          cfg.weight, widths[1].sizes["height"], widths[1].sizes["frame_width"]) / 1e9
    assert widths[1].sizes["gflop"] == pytest.approx(expected)
    mm = matmul_rate(cfg, "cpu", n=256)
    assert mm.sizes["gflop"] == pytest.approx(2 * 256 ** 3 / 1e9) and mm.sizes["gflops"] > 0
    summary = roofline_summary(widths, mm, cfg.model.encoder.width)
    assert summary["encoder_width"] == cfg.model.encoder.width
    assert summary["encoder_fraction_of_matmul"] == pytest.approx(widths[1].sizes["gflops"] / mm.sizes["gflops"],
                                                                  rel=1e-2)
    assert set(summary["widths"]) == {"8", str(cfg.model.encoder.width)}
