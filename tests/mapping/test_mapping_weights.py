import torch

from rnr.mapping.weights import pixel_weights


def test_beta_is_a_softmax_over_the_valid_pixels_of_each_image():
    gen = torch.Generator().manual_seed(0)
    logits = torch.randn(3, 4, 5, generator=gen)
    valid = torch.rand(3, 4, 5, generator=gen) > 0.4
    valid[2] = False  # an image with no valid pixel
    beta = pixel_weights(logits, valid)
    torch.testing.assert_close(beta[:2].sum(dim=(1, 2)), torch.ones(2))
    assert (beta[~valid] == 0).all() and (beta[2] == 0).all() and torch.isfinite(beta).all()
    for i in range(2):
        torch.testing.assert_close(beta[i][valid[i]], torch.softmax(logits[i][valid[i]], dim=0))


def test_gradient_is_finite_with_an_empty_image():
    logits = torch.randn(2, 3, 3, requires_grad=True)
    valid = torch.ones(2, 3, 3, dtype=torch.bool)
    valid[1] = False
    (pixel_weights(logits, valid) * torch.arange(9.0).view(1, 3, 3)).sum().backward()
    assert torch.isfinite(logits.grad).all() and logits.grad[0].abs().sum() > 0 and (logits.grad[1] == 0).all()


def test_without_logits_every_valid_pixel_weighs_one():
    valid = torch.rand(2, 4, 5) > 0.5
    beta = pixel_weights(None, valid)
    assert beta.dtype == torch.float32
    assert torch.equal(beta, valid.float())
