"""Time one autoencoder training step (forward, backward) with and without a loss setting, side by side.

Loads ``params.yaml`` and the resized training scenes, and alternates the two settings step by step on
the same model and the same draws, so host noise hits both alike; prints the median ms of each, their
ratio and a one-line summary.  The model's weights do not change (no optimiser step): only the cost is
measured.

    .venv/bin/python scripts/bench_training_step.py --set train_autoencoder.colour_retention=0.1 [--steps 20]
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import torch
import yaml

from rnr.config import TrainAutoencoderConfig, load_params, section_from_dict, to_dict
from rnr.data.store import load_split
from rnr.model import RNRMapModel, Variant
from rnr.training.autoencoder import ClipPieces, training_step


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--set", required=True, metavar="train_autoencoder.KEY=VALUE",
                        help="the setting to compare with params.yaml's")
    parser.add_argument("--steps", type=int, default=20, help="timed steps of each setting")
    parser.add_argument("--variant", default="true_true",
                        choices=["false_false", "true_false", "false_true", "true_true"])
    parser.add_argument("--params", type=Path, default=Path("params.yaml"))
    args = parser.parse_args()
    key, _, value = args.set.partition("=")
    section, _, name = key.partition(".")
    if section != "train_autoencoder" or not name or not value:
        raise SystemExit(f"--set {args.set!r}: expected train_autoencoder.KEY=VALUE")
    cfg = load_params(args.params)
    base = cfg.train_autoencoder
    # validated like params.yaml: an unknown key or a value out of range is a ConfigError naming it
    other = section_from_dict(TrainAutoencoderConfig, {**to_dict(base), name: yaml.safe_load(value)},
                              "train_autoencoder")
    weight, pe = (part == "true" for part in args.variant.split("_"))
    torch.manual_seed(cfg.train_seed)
    model = RNRMapModel(cfg.model, Variant(weight, pe))
    scenes = load_split(Path("data/resized"), "train")  # the resize stage's output, as train_autoencoder reads it
    settings = {"params.yaml": base, args.set: other}
    forwards = {label: ClipPieces(model, c.logit_l2, c.height_decorrelation, c.colour_retention, c.diagnostics,
                                  c.surface_colour_weight, c.colour_retention_level == "cell")
                for label, c in settings.items()}
    times: dict[str, list[float]] = {label: [] for label in settings}
    for step in range(args.steps + 1):  # step 0 of each: warm-up, not timed
        for label, tcfg in settings.items():
            start = time.perf_counter()
            loss, _ = training_step(model, scenes, tcfg, cfg.train_seed, step, forward=forwards[label])
            loss.backward()
            model.zero_grad(set_to_none=True)
            if step:
                times[label].append((time.perf_counter() - start) * 1e3)
    medians = {label: statistics.median(t) for label, t in times.items()}
    for label, ms in medians.items():
        print(f"{label:>40}: {ms:8.1f} ms per step (median of {args.steps})")
    ratio = medians[args.set] / medians["params.yaml"]
    print(f"{args.variant}: {args.set} costs {ratio:.3f}x params.yaml's training step "
          f"({medians[args.set]:.0f} against {medians['params.yaml']:.0f} ms, {torch.get_num_threads()} threads)")


if __name__ == "__main__":
    main()
