import itertools

import pytest
import torch

from rnr.config import EncoderConfig
from rnr.mapping.encoder import MapEncoder
from rnr.mapping.positional import position_channels
from rnr.mapping.weights import pixel_weights

CFG = EncoderConfig()


@pytest.mark.parametrize(("weight", "pe"), list(itertools.product([True, False], repeat=2)))
def test_shapes_at_the_resized_image_size(weight, pe):
    torch.manual_seed(0)
    encoder = MapEncoder(CFG, weight=weight, pe=pe)
    rgb, depth = torch.rand(2, 3, 102, 137), 5 * torch.rand(2, 1, 102, 137)
    depth[0, 0, 10:20, 30:40] = float("nan")  # a hole must not spread NaN
    position = torch.rand(2, position_channels(CFG.pe_bands), 102, 137) if pe else None
    with torch.no_grad():
        latents, logits = encoder(rgb, depth, position)
    assert latents.shape == (2, CFG.latent_dim, 102, 137) and torch.isfinite(latents).all()
    torch.testing.assert_close(latents.norm(dim=1), torch.ones(2, 102, 137))
    if weight:
        assert logits.shape == (2, 102, 137) and torch.isfinite(logits).all()
    else:
        assert logits is None


def test_position_features_are_required_exactly_when_pe_is_on():
    small = EncoderConfig(latent_dim=4, width=8, pe_bands=2)
    rgb, depth = torch.rand(1, 3, 5, 6), torch.rand(1, 1, 5, 6)
    with pytest.raises(ValueError, match="pe=True"):
        MapEncoder(small, weight=False, pe=True)(rgb, depth)
    with pytest.raises(ValueError, match="pe=False"):
        MapEncoder(small, weight=False, pe=False)(rgb, depth, torch.rand(1, 12, 5, 6))
    with pytest.raises(ValueError, match="channels"):
        MapEncoder(small, weight=False, pe=True)(rgb, depth, torch.rand(1, 3, 5, 6))


def test_a_fresh_weighted_encoder_starts_from_uniform_weights():
    encoder = MapEncoder(EncoderConfig(latent_dim=4, width=8, pe_bands=2), weight=True, pe=False)
    _, logits = encoder(torch.rand(1, 3, 5, 6), torch.rand(1, 1, 5, 6))
    beta = pixel_weights(logits, torch.ones(1, 5, 6, dtype=torch.bool))
    torch.testing.assert_close(beta, torch.full((1, 5, 6), 1 / 30))


def test_bounded_logits_keep_every_registered_pixel_in_the_weighted_map():
    """Even a head driven to extreme logits leaves every pixel a beta >= exp(-2 bound) / (H W)."""
    torch.manual_seed(0)
    encoder = MapEncoder(CFG, weight=True, pe=False)
    with torch.no_grad():
        encoder.logit_head.weight.normal_(0.0, 50.0)  # would give logits of +-hundreds unbounded
        latents, logits = encoder(torch.rand(1, 3, 40, 50), 3 * torch.rand(1, 1, 40, 50) + 0.5, None)
    assert logits.abs().max() <= CFG.logit_bound + 1e-5
    beta = pixel_weights(logits, torch.ones(1, 40, 50, dtype=torch.bool))
    bound = torch.exp(torch.tensor(-2 * CFG.logit_bound)) / (40 * 50)
    assert beta.min() >= bound * (1 - 1e-4) and (beta > 0).all()


def test_centred_logits_ignore_the_heads_common_mode():
    """With center_logits a constant added to every raw logit of an image changes nothing, so the
    common mode that softmax ignores cannot drift into the tanh bound; without it the bound flattens
    the logits as the constant grows (the dead head: every pixel at +bound, beta uniform)."""
    torch.manual_seed(0)
    rgb, depth = torch.rand(2, 3, 9, 11), 1 + torch.rand(2, 1, 9, 11)
    for center in (True, False):
        enc = MapEncoder(EncoderConfig(latent_dim=4, width=8, pe_bands=2, center_logits=center), weight=True, pe=False)
        torch.nn.init.normal_(enc.logit_head.weight, std=1.0)
        with torch.no_grad():
            _, before = enc(rgb, depth)
            enc.logit_head.bias.fill_(40.0)
            _, after = enc(rgb, depth)
        if center:
            torch.testing.assert_close(after, before, atol=1e-4, rtol=0)  # float error of +-40 raw
            torch.testing.assert_close(before.mean(dim=(1, 2)), torch.zeros(2), atol=0.5, rtol=0)
        else:
            assert after.std() < 0.1 * before.std() and after.min() > 0.99 * CFG.logit_bound


def test_zero_pe_init_starts_as_the_encoder_without_pe():
    """pe_init=zero: at initialisation the position features change nothing, the RGB-D weights have the
    scale of an encoder without PE (not the 3x smaller one PyTorch's default gives 40 input channels),
    the PE weights still get gradients, and the layers after the stem are drawn as with pe_init=shared."""
    torch.manual_seed(0)
    rgb, depth = torch.rand(1, 3, 9, 11), 1 + torch.rand(1, 1, 9, 11)
    cfg = EncoderConfig(latent_dim=4, width=16, pe_bands=6, pe_init="zero")
    torch.manual_seed(1)
    enc = MapEncoder(cfg, weight=True, pe=True)
    torch.manual_seed(1)
    shared = MapEncoder(EncoderConfig(latent_dim=4, width=16, pe_bands=6), weight=True, pe=True)
    torch.manual_seed(1)
    plain = MapEncoder(EncoderConfig(latent_dim=4, width=16, pe_bands=6), weight=True, pe=False)
    pos_a, pos_b = torch.rand(1, 36, 9, 11) * 2 - 1, torch.rand(1, 36, 9, 11) * 2 - 1
    with torch.no_grad():
        assert torch.equal(enc(rgb, depth, pos_a)[0], enc(rgb, depth, pos_b)[0])
        assert not torch.allclose(shared(rgb, depth, pos_a)[0], shared(rgb, depth, pos_b)[0])
    assert torch.count_nonzero(enc.stem.weight[:, 4:]) == 0
    ratio = enc.stem.weight[:, :4].std() / shared.stem.weight[:, :4].std()
    assert 2.5 < ratio < 4.0  # sqrt(40 / 4) = 3.16
    assert 0.8 < enc.stem.weight[:, :4].std() / plain.stem.weight.std() < 1.25
    assert torch.equal(enc.full.conv1.weight, shared.full.conv1.weight)
    latents, _ = enc(rgb, depth, pos_a)
    latents.square().mul(torch.rand_like(latents)).sum().backward()
    assert enc.stem.weight.grad[:, 4:].abs().sum() > 0


def test_pe_free_channels_do_not_see_the_positional_encoding():
    """pe_free_dim=K: the first K latent channels are the RGB-D-only tower's (unchanged when gamma(q) changes, norm
    sqrt(K / D)), the other D - K the PE tower's (changed), the whole latent unit-norm, and the PE tower's layers
    drawn as without the second tower."""
    rgb, depth = torch.rand(2, 3, 9, 11), 1 + torch.rand(2, 1, 9, 11)
    pos_a, pos_b = torch.rand(2, 36, 9, 11) * 2 - 1, torch.rand(2, 36, 9, 11) * 2 - 1
    torch.manual_seed(1)
    split = MapEncoder(EncoderConfig(latent_dim=8, width=16, pe_bands=6, pe_free_dim=3), weight=True, pe=True)
    torch.manual_seed(1)
    one = MapEncoder(EncoderConfig(latent_dim=8, width=16, pe_bands=6), weight=True, pe=True)
    with torch.no_grad():
        a, logits_a = split(rgb, depth, pos_a)
        b, _ = split(rgb, depth, pos_b)
    assert a.shape == (2, 8, 9, 11) and logits_a.shape == (2, 9, 11)
    assert torch.equal(a[:, :3], b[:, :3])
    assert not torch.allclose(a[:, 3:], b[:, 3:])
    torch.testing.assert_close(a.norm(dim=1), torch.ones(2, 9, 11))
    torch.testing.assert_close(a[:, :3].norm(dim=1), torch.full((2, 9, 11), (3 / 8) ** 0.5))
    assert torch.equal(split.stem.weight, one.stem.weight) and torch.equal(split.coarse.conv2.weight,
                                                                           one.coarse.conv2.weight)


def test_pe_free_dim_is_ignored_without_pe_and_leaves_the_saved_layers_alone():
    """Without PE the encoder is PE-free already: pe_free_dim adds no tower; with K = 0 the parameter names are the
    one-tower encoder's (models saved before the option load unchanged)."""
    plain = MapEncoder(EncoderConfig(latent_dim=8, width=16, pe_free_dim=3), weight=False, pe=False)
    assert plain.pe_free is None and plain.latent_head.out_channels == 8
    names = set(MapEncoder(EncoderConfig(latent_dim=8, width=16), weight=True, pe=True).state_dict())
    assert names == {n for n in MapEncoder(EncoderConfig(latent_dim=8, width=16, pe_free_dim=3), weight=True,
                                                  pe=True).state_dict() if not n.startswith("pe_free")}
    with pytest.raises(ValueError, match="pe_free_dim"):
        MapEncoder(EncoderConfig(latent_dim=8, width=16, pe_free_dim=8), weight=True, pe=True)
