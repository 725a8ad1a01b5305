"""Table I on the real RGB-D fixture: the four trained autoencoders applied to an unseen real scene.

Not a DVC stage: the fixture lives outside the repository (``../shared/fixtures``).  Uses the trained default
models (``dvc repro train_autoencoder`` first); see :mod:`rnr.evaluation.fixture_recon` for what is measured.
Writes ``reports/fixture_recon.json``, ``reports/tables/recon_fixture.md`` and
``reports/figures/recon_fixture.png`` (ground truth beside RNR-Map's and RNR-Map++'s renders).

    python scripts/eval_fixture_recon.py [--root ../shared/fixtures/scannet_sun3d_studyroom/export]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from tqdm import tqdm

from rnr.config import load_params
from rnr.evaluation.fixture_recon import load_real_scene, recon_on_scene
from rnr.evaluation.recon import LpipsMetric
from rnr.io.atomic import atomic_write_json, atomic_write_text
from rnr.model import Variant, load_model
from rnr.reporting.fixture_table import fixture_recon_markdown, plot_fixture_samples
from rnr.reporting.recon_table import VARIANT_ORDER

NAME = "scene_sun3d_studyroom"
REPO = Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--root", type=Path, default=REPO / "../shared/fixtures/scannet_sun3d_studyroom/export")
    ap.add_argument("--scene", default=NAME)
    ap.add_argument("--models", type=Path, default=REPO / "models/autoencoder")
    ap.add_argument("--out", type=Path, default=REPO / "reports")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    cfg = load_params(REPO / "params.yaml")
    scene, info = load_real_scene(args.root, args.scene, cfg)
    lpips_metric = LpipsMetric(cfg.eval_recon.lpips)
    results, samples = {}, {}
    for tag in tqdm(VARIANT_ORDER, desc="fixture recon", unit="variant"):
        weight, pe = (flag == "true" for flag in tag.split("_"))
        model = load_model(args.models / f"{tag}.pt", cfg.model, Variant(weight, pe)).eval()
        results[tag] = recon_on_scene(model, scene, cfg, lpips_metric)
        sample = results[tag].pop("samples")
        if tag in ("false_false", "true_true"):
            samples[tag] = sample
    synthetic_path = args.out / "recon.json"
    synthetic = None
    if synthetic_path.exists():
        recon = json.loads(synthetic_path.read_text())["recon"]
        synthetic = {t: recon[t]["full"]["psnr"] for t in VARIANT_ORDER if t in recon}
    reason = "" if lpips_metric.available else lpips_metric.reason
    atomic_write_json(args.out / "fixture_recon.json",
                      {"scene": args.scene, "frames": len(scene), "map_frames": int(len(scene.map_frames)),
                       "gravity": info["gravity"], "lpips_reason": reason, "recon": results,
                       "seconds": round(time.perf_counter() - t0, 1)})
    atomic_write_text(args.out / "tables/recon_fixture.md",
                      f"# Table I on the real fixture scene ({args.scene})\n\n"
                      + fixture_recon_markdown(results, synthetic, reason))
    plot_fixture_samples(samples, args.out / "figures/recon_fixture.png")
    r = results
    print(f"fixture recon: {len(scene)} frames; Full PSNR RNR-Map {r['false_false']['full']['psnr']:.2f} dB, "
          f"RNR-Map++ {r['true_true']['full']['psnr']:.2f} dB ({time.perf_counter() - t0:.0f} s) "
          f"-> {args.out / 'tables/recon_fixture.md'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
