"""Cross-correlation of key features with all R rotated query templates at once (FFT), and its direct reference.

For key features ``Fk`` [C, U, V] and templates ``T`` [R, C, w, w] whose camera cell is (c, c),

    score[r, u, v] = sum_c sum_ij Fk[c, u + i - c, v + j - c] * T[r, c, i, j]     (zeros outside the key)

i.e. the template's camera cell lands on key cell (u, v).  The FFT path zero-pads both to P x P with
P >= U + max(c, w - 1 - c) (no wrap-around reaches a kept output), multiplies the key spectrum by the
conjugate template spectra, sums the channels, transforms back and rolls the camera cell to the corner.
The key spectrum is fixed per map (``KeyMap`` in ``net.py`` caches it).  Scores are divided by each
rotation's count of valid template cells by the caller (``normalise_scores``).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor

from rnr.localization.query import camera_cell

_FAST = (2, 3, 5)


def fft_size(n: int, w: int) -> int:
    """The smallest 2-3-5-smooth P >= n + max(c, w - 1 - c) for a key side ``n`` and template side ``w``."""
    c = camera_cell(w)
    p = n + max(c, w - 1 - c)
    while True:
        m = p
        for f in _FAST:
            while m % f == 0:
                m //= f
        if m == 1:
            return p
        p += 1


def key_spectrum(Fk: Tensor, P: int) -> Tensor:
    """rfft2 of the key features ``Fk`` [C, U, V] zero-padded to P x P -> [C, P, P // 2 + 1] complex."""
    return torch.fft.rfft2(Fk, s=(P, P))


def correlate_fft(spectrum: Tensor, templates: Tensor, out_shape: tuple[int, int]) -> Tensor:
    """Scores of templates [..., R, C, w, w] against a key spectrum [C, P, P//2+1] -> [..., R, U, V] (unnormalised)."""
    P = spectrum.shape[-2]
    w = templates.shape[-1]
    c = camera_cell(w)
    T = torch.fft.rfft2(templates, s=(P, P))  # [..., R, C, P, P//2+1]
    prod = (spectrum * T.conj()).sum(dim=-3)  # conj(template) * key, summed over channels
    corr = torch.fft.irfft2(prod, s=(P, P))  # corr[k] = sum_i Fk[k + i] T[i] (circular)
    corr = torch.roll(corr, shifts=(c, c), dims=(-2, -1))  # score[u] = corr[u - c]
    U, V = out_shape
    return corr[..., :U, :V]


def correlate_direct(Fk: Tensor, templates: Tensor) -> Tensor:
    """The reference: ``F.conv2d`` of ``Fk`` [C, U, V] with templates [R, C, w, w] -> [R, U, V] (unnormalised)."""
    w = templates.shape[-1]
    c = camera_cell(w)
    padded = F.pad(Fk.unsqueeze(0), (c, w - 1 - c, c, w - 1 - c))
    return F.conv2d(padded, templates)[0]


def normalise_scores(scores: Tensor, valid: Tensor) -> Tensor:
    """Divide ``scores`` [..., R, U, V] by each rotation's count of valid template cells (``valid`` [..., R, w, w])."""
    counts = valid.flatten(-2).sum(-1).clamp_min(1.0)
    return scores / counts[..., None, None]
