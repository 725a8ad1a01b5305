"""The encoder's inference path in bfloat16 / channels-last against the float32 encoder."""

import pytest
import torch

from rnr.config import EncoderConfig
from rnr.inference.fast_encoder import InferenceEncoder, inference_encoder, with_inference_precision
from rnr.mapping import MapEncoder


def _encoder(weight=True, pe=True):
    torch.manual_seed(0)
    enc = MapEncoder(EncoderConfig(latent_dim=8, width=16, pe_bands=2), weight=weight, pe=pe).eval()
    with torch.no_grad():  # non-zero logit head, as after training
        if weight:
            enc.logit_head.weight.normal_(0, 0.3)
    return enc


def _inputs(enc, h=29, w=37):
    g = torch.Generator().manual_seed(1)
    rgb, depth = torch.rand(2, 3, h, w, generator=g), torch.rand(2, 1, h, w, generator=g) * 5
    position = torch.rand(2, enc.in_channels - 4, h, w, generator=g) * 2 - 1 if enc.pe else None
    return rgb, depth, position


def test_float32_without_channels_last_is_the_encoder_itself():
    enc = _encoder()
    assert inference_encoder(enc) is enc


@pytest.mark.parametrize("weight,pe", [(True, True), (False, False)])
def test_channels_last_float32_equals_the_encoder(weight, pe):
    enc = _encoder(weight, pe)
    args = _inputs(enc)
    with torch.no_grad():
        ref_lat, ref_log = enc(*args)
        fast = inference_encoder(_encoder(weight, pe), "float32", channels_last=True)
        lat, log = fast(*args)
    assert isinstance(fast, InferenceEncoder) and (fast.weight, fast.pe) == (weight, pe)
    assert lat.dtype == torch.float32 and lat.is_contiguous()
    torch.testing.assert_close(lat, ref_lat, rtol=1e-5, atol=1e-5)
    if weight:
        torch.testing.assert_close(log, ref_log, rtol=1e-5, atol=1e-5)
    else:
        assert log is None and ref_log is None


def test_bfloat16_stays_close_to_float32_and_returns_unit_float32_latents():
    enc = _encoder()
    args = _inputs(enc)
    with torch.no_grad():
        ref_lat, ref_log = enc(*args)
        lat, log = inference_encoder(_encoder(), "bfloat16", channels_last=True)(*args)
    assert lat.dtype == log.dtype == torch.float32
    torch.testing.assert_close(lat.norm(dim=1), torch.ones_like(lat[:, 0]), rtol=1e-5, atol=1e-5)
    cos = (lat * ref_lat).sum(1)
    assert float(cos.min()) > 0.97 and float(cos.median()) > 0.999
    assert float((log - ref_log).abs().max()) < 0.1
    assert float((lat - ref_lat).abs().max()) > 0  # it did run in lower precision


def test_an_unknown_dtype_is_refused():
    with pytest.raises(ValueError, match="bfloat16"):
        InferenceEncoder(_encoder(), "float16")


def _tiny_model(inference):
    from rnr.config import from_dict
    from rnr.model import RNRMapModel, Variant
    from tests.reliability.tiny_project import TINY_PARAMS

    cfg = from_dict({**TINY_PARAMS, "inference": inference})
    torch.manual_seed(0)
    return cfg, RNRMapModel(cfg.model, Variant(weight=True, pe=True)).eval()


def test_float32_in_the_default_layout_leaves_the_model_untouched():
    cfg, model = _tiny_model({"channels_last": False})
    encoder = model.encoder
    assert with_inference_precision(model, cfg.inference) is model and model.encoder is encoder


def test_the_default_inference_params_run_the_encoder_channels_last_in_float32():
    """The default since 2026-12-22 (its latents equal the encoder's within float32 rounding:
    test_channels_last_float32_equals_the_encoder)."""
    cfg, model = _tiny_model({})
    assert (cfg.inference.dtype, cfg.inference.channels_last) == ("float32", True)
    assert with_inference_precision(model, cfg.inference) is model
    assert isinstance(model.encoder, InferenceEncoder) and model.encoder.channels_last


def test_a_bfloat16_inference_param_builds_a_map_close_to_the_float32_one():
    """What build_maps does with ``inference.dtype: bfloat16``: the same cells observed, latents close."""
    from rnr.evaluation.recon import build_scene_map
    from tests.reliability.tiny_project import tiny_frames

    scene = tiny_frames(13)
    cfg32, model32 = _tiny_model({})
    cfg16, model16 = _tiny_model({"dtype": "bfloat16", "channels_last": True})
    with_inference_precision(model16, cfg16.inference)
    assert isinstance(model16.encoder, InferenceEncoder) and model16.encoder.dtype == "bfloat16"
    with torch.no_grad():
        ref, _ = build_scene_map(model32, scene, cfg32)
        fast, _ = build_scene_map(model16, scene, cfg16)
    seen = ref.N > 0
    assert torch.equal(seen, fast.N > 0)
    cos = torch.nn.functional.cosine_similarity(ref.latents()[:, seen], fast.latents()[:, seen], dim=0)
    assert cos.min() > 0.9 and cos.median() > 0.99


def test_an_unknown_inference_dtype_param_is_a_config_error():
    from rnr.config import ConfigError, from_dict

    with pytest.raises(ConfigError, match="inference.dtype"):
        from_dict({"inference": {"dtype": "float16"}})


def test_bfloat16_on_a_cpu_that_only_emulates_it_warns_and_float32_never_does():
    """The warning follows what oneDNN reports for this CPU (an AVX2-only CPU emulates bfloat16)."""
    import warnings

    from rnr.inference.fast_encoder import cpu_bfloat16_native

    native = cpu_bfloat16_native()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        inference_encoder(_encoder(), "float32", channels_last=True)
        assert not [w for w in caught if "bfloat16" in str(w.message)]
        inference_encoder(_encoder(), "bfloat16", channels_last=True)
    warned = [w for w in caught if "without native bfloat16" in str(w.message)]
    assert len(warned) == (1 if native is False else 0)
    if warned:
        assert warned[0].category is RuntimeWarning and "inference.dtype: float32" in str(warned[0].message)
