"""Table I on the real fixture scene (:mod:`rnr.evaluation.fixture_recon`): Markdown and the renders' figure."""

from __future__ import annotations

import math
from typing import Any

from rnr.reporting.recon_table import VARIANT_LABELS, VARIANT_ORDER, plot_recon_samples


def _f(value: float | None, digits: int) -> str:
    return "n/a" if value is None or (isinstance(value, float) and math.isnan(value)) else f"{value:.{digits}f}"


def fixture_recon_markdown(results: dict[str, dict[str, Any]], synthetic_full_psnr: dict[str, float] | None = None,
                           lpips_reason: str = "") -> str:
    """One row per variant (Table I's order) of ``results`` (tag -> :func:`recon_on_scene`'s output without
    samples): PSNR and SSIM on the Seen, Unseen and Full frames, the map gain and the observed cells; the Full
    PSNR on the synthetic test scenes beside them when ``synthetic_full_psnr`` (tag -> dB) is given."""
    synthetic = synthetic_full_psnr or {}
    head = ["Weight", "PE", "Seen PSNR", "Seen SSIM", "Unseen PSNR", "Unseen SSIM", "Full PSNR", "Full SSIM",
            "map gain (dB)", "observed cells"] + (["Full PSNR, synthetic test scenes"] if synthetic else [])
    rows = ["| " + " | ".join(head) + " |", "|:-:|:-:|" + "--:|" * (len(head) - 2)]
    for tag in (t for t in VARIANT_ORDER if t in results):
        r = results[tag]
        weight, pe = (flag == "true" for flag in tag.split("_"))
        cells = ["✓" if weight else "✗", "✓" if pe else "✗"]
        for s in ("seen", "unseen", "full"):
            cells += [_f(r[s].get("psnr"), 2), _f(r[s].get("ssim"), 3)]
        cells += [f"{r['full']['map_gain_db']:+.2f}", str(r["map"]["observed_cells"])]
        if synthetic:
            cells.append(_f(synthetic.get(tag), 2))
        rows.append("| " + " | ".join(cells) + " |")
    any_r = next(iter(results.values()))
    note = (f"Frames: {any_r['seen']['frames']} Seen (the map's 10 %), {any_r['unseen']['frames']} Unseen, "
            f"{any_r['full']['frames']} Full. Map gain: Full PSNR minus the same renderer's on a map of zero latents.")
    if lpips_reason:
        note += f" LPIPS n/a: {lpips_reason}."
    return "\n".join(rows) + "\n\n" + note + "\n"


def plot_fixture_samples(samples: dict[str, dict[str, Any]], path) -> None:
    """Ground truth beside RNR-Map's and RNR-Map++'s renders of unseen frames of the real scene."""
    plot_recon_samples(samples, path, {t: VARIANT_LABELS[t] for t in samples},
                       suptitle="Renders of unseen frames of the real scene (models trained on the synthetic scenes)")
