"""F_k / F_q U-Nets: shapes for any size, and the receptive radius the key-map crop relies on."""

import pytest
import torch

from rnr.localization.unet import UNet


@pytest.mark.parametrize("size", [(16, 16), (13, 19)])
def test_output_keeps_the_input_size(size):
    torch.manual_seed(0)
    net = UNet(5, 3, width=4, levels=2)
    assert net(torch.randn(2, 5, *size)).shape == (2, 3, *size)


@pytest.mark.parametrize("levels", [1, 2, 3])
def test_receptive_radius_bounds_the_true_dependence(levels):
    torch.manual_seed(0)
    net = UNet(2, 1, width=4, levels=levels)
    n = 2 * net.receptive_radius + 24
    x = torch.randn(1, 2, n, n, requires_grad=True)
    centre = n // 2
    net(x)[0, 0, centre, centre].backward()
    rows, cols = torch.nonzero(x.grad[0].abs().sum(0) > 0, as_tuple=True)
    reach = int(max((rows - centre).abs().max(), (cols - centre).abs().max()))
    assert reach <= net.receptive_radius
    assert reach >= 0.75 * net.receptive_radius  # not a loose bound (max-pooling hides some inputs from the gradient)


def test_a_frame_does_not_depend_on_its_batch():
    torch.manual_seed(0)
    net = UNet(3, 2, width=4, levels=2)
    x = torch.randn(3, 3, 12, 12)
    torch.testing.assert_close(net(x)[1:2], net(x[1:2]))
