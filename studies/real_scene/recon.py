"""Real-scene stage ``recon``: Table I on the real fixture scene, the main pipeline's four trained autoencoders
(``--models``: ``models/autoencoder``) applied to it (:mod:`studies.real_scene.fixture_recon`).  Writes the
metrics, the table (beside the Full PSNR on the synthetic test scenes, ``--synthetic``: ``reports/recon.json``)
and the figure (ground truth beside RNR-Map's and RNR-Map++'s renders)."""

import json
import time
from pathlib import Path

from rnr.config import Config
from rnr.evaluation.recon import LpipsMetric
from rnr.io.atomic import atomic_write_json, atomic_write_text
from rnr.model import load_model
from studies.common import TAGS, paths, run_study_stage, variant_from_tag
from studies.real_scene.fixture_recon import fixture_recon_markdown, plot_fixture_samples, recon_on_scene
from studies.real_scene.scene import load_fixture

ARGUMENTS = paths("fixture", "models", "synthetic", "metrics", "table", "figure")


def main(cfg: Config, fixture: Path, models: Path, synthetic: Path, metrics: Path, table: Path, figure: Path) -> str:
    t0 = time.perf_counter()
    scene, info = load_fixture(fixture, cfg)
    lpips_metric = LpipsMetric(cfg.eval_recon.lpips)
    results, samples = {}, {}
    for tag in TAGS:
        model = load_model(models / f"{tag}.pt", cfg.model, variant_from_tag(tag)).eval()
        results[tag] = recon_on_scene(model, scene, cfg, lpips_metric)
        sample = results[tag].pop("samples")
        if tag in ("false_false", "true_true"):
            samples[tag] = sample
    recon = json.loads(synthetic.read_text())["recon"]
    synthetic_psnr = {t: recon[t]["full"]["psnr"] for t in TAGS if t in recon}
    reason = "" if lpips_metric.available else lpips_metric.reason
    atomic_write_json(metrics,
                      {"scene": fixture.name, "frames": len(scene), "map_frames": int(len(scene.map_frames)),
                       "gravity": info["gravity"], "lpips_reason": reason, "recon": results,
                       "seconds": round(time.perf_counter() - t0, 1)})
    atomic_write_text(table, f"# Table I on the real fixture scene ({fixture.name})\n\n"
                      + fixture_recon_markdown(results, synthetic_psnr, reason))
    plot_fixture_samples(samples, figure)
    return (f"{len(scene)} frames; Full PSNR RNR-Map {results['false_false']['full']['psnr']:.2f} dB, RNR-Map++ "
            f"{results['true_true']['full']['psnr']:.2f} dB ({time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    run_study_stage("studies.real_scene.recon", main, __doc__, ARGUMENTS)
