"""Train an autoencoder with a long-run profile, across as many sessions as it takes, and release it.

    PYTHONPATH=. .venv/bin/python scripts/release_autoencoder.py true true --profile configs/long.yaml --steps-now 2000
    git add released/   # the checkpoint, its session log and, once the last step is done, the release

Each call trains at most ``--steps-now`` steps from ``released/checkpoints/autoencoder/<weight>_<pe>.ckpt`` (committed
with the release, so the next session resumes where this one stopped) and, at the profile's last step, writes
``released/autoencoder/<weight>_<pe>.{pt,json}`` (the model and its provenance: rnr/training/released.py). The
params are ``params.yaml`` with the profile merged in memory; to make the default pipeline start from the release,
merge the same profile into params.yaml (``python -m rnr.config apply <profile>``) and set
``train_autoencoder.init: released``. Needs ``data/resized`` (``dvc repro resize``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from rnr.config import params_with_overlay
from rnr.model import Variant
from rnr.training.released import RELEASE_DIR, train_release


def flag(text: str) -> bool:
    if text not in ("true", "false"):
        raise argparse.ArgumentTypeError(f"expected true or false, got {text!r}")
    return text == "true"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("weight", type=flag, help="weighted map (eq. 6): true | false")
    parser.add_argument("pe", type=flag, help="positional encoding (eq. 5): true | false")
    parser.add_argument("--profile", required=True, help="the long-run profile merged into params.yaml in memory")
    parser.add_argument("--params", default="params.yaml")
    parser.add_argument("--steps-now", type=int, default=None, help="train at most this many steps in this session")
    parser.add_argument("--resized", type=Path, default=Path("data/resized"))
    parser.add_argument("--out", type=Path, default=RELEASE_DIR)
    parser.add_argument("--checkpoint", type=Path, default=None,
                        help="default: released/checkpoints/autoencoder/<weight>_<pe>.ckpt")
    args = parser.parse_args()
    variant = Variant(weight=args.weight, pe=args.pe)
    cfg = params_with_overlay(args.profile, args.params)
    checkpoint = args.checkpoint or Path("released/checkpoints/autoencoder") / f"{variant.tag}.ckpt"
    state = train_release(cfg, variant, args.resized, checkpoint, args.out, args.profile, args.steps_now)
    if state["released"]:
        print(f"release_autoencoder {variant.tag}: released after {state['steps']} steps into {args.out}")
    else:
        print(f"release_autoencoder {variant.tag}: step {state['step']} of {state['steps']}; commit {checkpoint} "
              "and its .sessions.json, and run again to go on")


if __name__ == "__main__":
    main()
