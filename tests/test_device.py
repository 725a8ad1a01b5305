"""Device selection from the top-level ``device`` parameter (CPU-only checks)."""

import pytest
import torch

from rnr.device import describe_device, resolve_device


def test_cpu_and_auto():
    assert resolve_device("cpu") == torch.device("cpu")
    assert resolve_device(" CPU ") == torch.device("cpu")
    expected = "cuda" if torch.cuda.is_available() else "cpu"
    assert resolve_device("auto").type == expected
    assert describe_device(torch.device("cpu")) == "cpu"


@pytest.mark.skipif(torch.cuda.is_available(), reason="a GPU is present")
def test_cuda_asked_for_without_a_gpu_is_a_clear_error():
    with pytest.raises(ValueError, match=r"device 'cuda' was asked for but .*set device: auto or device: cpu"):
        resolve_device("cuda")
    with pytest.raises(ValueError, match="cuda:1"):
        resolve_device("cuda:1")


def test_unknown_name_is_an_error():
    with pytest.raises(ValueError, match="unknown device 'gpu'"):
        resolve_device("gpu")
