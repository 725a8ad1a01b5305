"""Table I against training length (:mod:`rnr.evaluation.training_length`).

Not a DVC stage: it trains each variant once to the longest step count (in the lane of that count) and
evaluates the models it held at the shorter counts in their own lanes, ``<runs>/steps<K>``, which share the
repository's ``data/resized``.  The learning rate is constant and each step's draws depend on (seed, step)
only, so the model at step K of the long run is the model ``train_autoencoder.steps=K`` trains.

    dvc repro resize                                                  # the data the lanes share
    python scripts/training_length.py run --steps 600 1200 1800 --variants false_false true_true
    python scripts/training_length.py table --steps 600 1200 1800 --variants false_false true_true

``--seed`` picks the training seed (default: params.yaml's), ``--set KEY=VALUE`` other params of every lane.
Run it with nothing else on the CPU: the stages use every core.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

from rnr.config import load_params
from rnr.data.store import load_split
from rnr.evaluation.seed_study import (
    params_seed,
    parse_override,
    prepare_lane,
    result_path,
    run_script,
    variant_args,
    variant_from_tag,
)
from rnr.evaluation.training_length import (
    lane_for_steps,
    length_markdown,
    plot_training_length,
    read_length_results,
    summarise_lengths,
    train_with_snapshots,
    training_history,
)
from rnr.io.atomic import atomic_write_json, atomic_write_text
from rnr.reporting.recon_table import VARIANT_ORDER

REPO = Path(__file__).resolve().parents[1]
EVAL_STAGES = ("build_maps", "eval_recon")


def train_variant(lanes: dict[int, Path], tag: str) -> None:
    """Train ``tag`` in the longest lane, writing each shorter lane's model at its step count."""
    longest = max(lanes)
    lane = lanes[longest]
    cfg = load_params(lane / "params.yaml")
    variant = variant_from_tag(tag)
    model = lane / "models" / "autoencoder" / f"{tag}.pt"
    snapshots = {k: lanes[k] / "models" / "autoencoder" / f"{tag}.pt" for k in lanes if k != longest}
    checkpoint = lane / "checkpoints" / "autoencoder" / f"{tag}.ckpt"
    legs: list[dict] = []
    if model.is_file() and all(p.is_file() for p in snapshots.values()):
        print(f"{tag}: trained to {longest} steps already, skipped", flush=True)
    else:
        scenes = load_split(lane / "data" / "resized", "train", cfg.runtime.scene_cache)
        legs = train_with_snapshots(cfg, variant, scenes, model, checkpoint, snapshots)
    history = training_history(checkpoint)  # the whole run's, also when training was skipped
    for k, lane_k in lanes.items():
        tail = [h for h in history if h["step"] < k][-max(1, k // 10):]
        stats = {"variant": tag, "steps": k, "trained_in": os.path.relpath(lane, REPO),
                 "seconds_per_step": [leg["seconds_per_step"] for leg in legs],
                 "final_loss": round(sum(h["loss"] for h in tail) / len(tail), 5)}
        if variant.weight and "logit_std" in tail[0]:
            stats["logit_std"] = round(sum(h["logit_std"] for h in tail) / len(tail), 4)
            stats["logit_saturated"] = round(sum(h["logit_saturated"] for h in tail) / len(tail), 4)
        atomic_write_json(lane_k / "reports" / "stages" / f"train_autoencoder_{tag}.json", stats)
    if not legs:
        return
    leg_times = ", ".join(f"{leg['seconds']} s" for leg in legs)
    print(f"{tag}: trained to {longest} steps ({leg_times} per leg), models at {sorted(lanes)} steps", flush=True)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("command", choices=("run", "table"))
    ap.add_argument("--steps", type=int, nargs="+", required=True, help="step counts; the longest is trained")
    ap.add_argument("--variants", nargs="+", default=list(VARIANT_ORDER), choices=VARIANT_ORDER)
    ap.add_argument("--seed", type=int, default=None, help="training seed (default: params.yaml's)")
    ap.add_argument("--runs", type=Path, default=REPO / "runs" / "training_length", help="where the lanes live")
    ap.add_argument("--set", dest="overrides", nargs="+", default=[], metavar="KEY=VALUE",
                    help="other params of every lane")
    ap.add_argument("--out", type=Path, default=REPO / "reports",
                    help="table: where training_length.json, tables/recon_steps.md and figures/recon_steps.png go")
    args = ap.parse_args(argv)
    seed = params_seed(REPO) if args.seed is None else args.seed
    runs = args.runs.resolve() / f"seed{seed}"  # absolute: lanes are named relative to the repository
    if any(k <= 0 for k in args.steps):
        raise ValueError(f"--steps {args.steps}: every count must be positive")
    if args.command == "run":
        overrides = dict(parse_override(text) for text in args.overrides)
        if "train_autoencoder.steps" in overrides:
            raise ValueError("train_autoencoder.steps is set by --steps")
        lanes = {k: prepare_lane(REPO, lane_for_steps(runs, k), seed, {**overrides, "train_autoencoder.steps": str(k)})
                 for k in sorted(set(args.steps))}
        for tag in args.variants:
            train_variant(lanes, tag)
            for lane in lanes.values():
                if result_path(lane, tag).is_file():
                    continue
                for stage in EVAL_STAGES:
                    print(f"{lane}: {stage} {tag}", flush=True)
                    subprocess.run([sys.executable, "-m", f"stages.{stage}", *variant_args(tag)], cwd=lane, check=True)
        return 0
    summary = summarise_lengths(read_length_results(runs, args.steps, seed, args.variants))
    summary["seed"] = seed
    text = length_markdown(summary, seed)
    longest = lane_for_steps(runs, max(args.steps))
    checkpoints = longest / "checkpoints" / "autoencoder"
    histories = {tag: training_history(checkpoints / f"{tag}.ckpt") for tag in args.variants}
    atomic_write_json(args.out / "training_length.json", summary)
    atomic_write_text(args.out / "tables" / "recon_steps.md", text)
    plot_training_length(summary, histories, args.out / "figures" / "recon_steps.png")
    print(text)
    return 0


if __name__ == "__main__":
    run_script(main, "training_length")
